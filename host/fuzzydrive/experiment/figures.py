"""The experiment's figures: trajectories and the hybrid's gains on the paper's paths, the
envelope's heat-maps of hybrid − PID, the varied robots' violins of the paired differences.

Every series is told apart by colour *and* line style / marker (`CTRL_STYLE`), axes carry
units, legends sit outside the data.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzydrive.experiment.aggregate import Aggregate, PairedRow, ctrl_label
from fuzzydrive.experiment.metrics import window
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.experiment.scenarios import (
    ENVELOPE_HEADINGS_DEG,
    ENVELOPE_OFFSETS_M,
    ENVELOPE_SPEEDS_M_S,
    SCENARIO_NAMES,
    TUNING_CELLS,
    Cell,
    scenario_set_of,
)
from fuzzydrive.session.logfile import read_log
from fuzzydrive.session.logplot import plot_log

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: controller -> (colour, line style, marker): distinguishable in colour and in grey.
CTRL_STYLE: dict[str, tuple[str, Any, str]] = {
    "pid": ("#0072B2", "-", "o"),
    "flc": ("#009E73", "--", "s"),
    "hybrid": ("#D55E00", "-.", "^"),
    "kanayama": ("#CC79A7", ":", "D"),
    "alg2": ("#E69F00", (0, (5, 1, 1, 1, 1, 1)), "v"),
}
_FALLBACK = ("#555555", (0, (1, 1)), "x")

#: The envelope's heat-map metrics (ground truth): metric -> (title, unit).
HEATMAP_METRICS: dict[str, tuple[str, str]] = {
    "gt_iae_transient_cm_s": ("transient IAE of the position error", "cm·s"),
    "gt_overshoot_path_cm": ("overshoot beyond the path", "cm"),
}
#: The varied robots' violin metrics (ground truth): metric -> (label, unit).
VIOLIN_METRICS: dict[str, tuple[str, str]] = {
    "gt_iae_transient_cm_s": ("transient IAE", "cm·s"),
    "gt_overshoot_path_cm": ("overshoot", "cm"),
    "gt_steady_xte_mean_cm": ("cross-track error after settling", "cm"),
    "gt_avg_error_cm": ("average error (composite)", "cm"),
}


def style(c: str) -> tuple[str, Any, str]:
    return CTRL_STYLE.get(c, _FALLBACK)


def _figure(**kw: Any) -> Figure:
    # matplotlib only when a figure is drawn (about a second of start-up otherwise)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # noqa: PLC0415

    return Figure(**kw)


def _example_logs(results: list[RunResult]) -> dict[tuple[str, str, str], dict[str, Path]]:
    """For each (gains, paper scenario, disturbance): the lowest seed's log per controller."""
    out: dict[tuple[str, str, str], dict[str, Path]] = defaultdict(dict)
    paper = [r for r in results if scenario_set_of(r.spec.scenario.key) == "paper"]
    seed0 = min((r.spec.seed for r in paper), default=0)
    for r in paper:
        if r.spec.seed == seed0 and r.ok:
            g, s, d, c = r.spec.key()
            out[(g, s, d)][c] = r.spec.log_path
    return out


def _order(cs: list[str]) -> list[str]:
    known = list(CTRL_STYLE)
    return sorted(cs, key=lambda c: (known.index(c) if c in known else len(known), c))


def trajectory_figures(results: list[RunResult], out_dir: Path) -> list[tuple[str, Path]]:
    """Per gain set and paper path: odometry and true trajectories of every controller (one
    column per disturbance) and the true position error over time."""
    figs: list[tuple[str, Path]] = []
    ex = _example_logs(results)
    seed0 = min((r.spec.seed for r in results), default=0)
    by_gs: dict[tuple[str, str], list[str]] = defaultdict(list)
    for g, s, d in sorted(ex):
        by_gs[(g, s)].append(d)
    for (g, s), dists in sorted(by_gs.items()):
        n = len(dists)
        fig = _figure(figsize=(3.8 * n + 0.6, 10.0), layout="constrained")
        axs = fig.subplots(3, n, squeeze=False)
        for j, d in enumerate(dists):
            a_odo, a_gt, b = axs[0, j], axs[1, j], axs[2, j]
            ref_done = False
            ctrls = _order(list(ex[(g, s, d)]))
            for k, c in enumerate(ctrls):
                cols, meta = read_log(ex[(g, s, d)][c])
                w = window(cols, meta)
                if not ref_done:
                    for a in (a_odo, a_gt):
                        a.plot(w.ref_x, w.ref_y, color="0.2", lw=2.2, alpha=0.35, label="reference")
                    ref_done = True
                col, ls, mk = style(c)
                every = (k * 7, max(1, len(w.t) // 12))  # markers staggered: no overprint
                kw = {"color": col, "ls": ls, "lw": 1.2, "marker": mk, "ms": 4.5,
                      "markevery": every, "label": ctrl_label(c)}  # fmt: skip
                a_odo.plot(w.x, w.y, **kw)
                if w.gt_x is not None and w.gt_y is not None:
                    a_gt.plot(w.gt_x, w.gt_y, **kw)
                    eg = 100 * np.hypot(w.gt_x - w.ref_x, w.gt_y - w.ref_y)
                    b.plot(w.t, eg, **kw)
                else:
                    b.plot(w.t, 100 * np.hypot(w.x - w.ref_x, w.y - w.ref_y), **kw)
            for a, what in ((a_odo, "odometry"), (a_gt, "ground truth")):
                a.set_aspect("equal", adjustable="datalim")
                a.set(xlabel="x [m]", ylabel="y [m]", title=f"{s}, {d}: {what}")
                a.grid(alpha=0.3)
            b.axhline(5.0, color="0.4", lw=0.8, ls=(0, (4, 2)), label="5 cm band")
            b.set(xlabel="time [s]", ylabel="position error, ground truth [cm]",
                  title=f"{s}, {d}: error to the reference")  # fmt: skip
            b.grid(alpha=0.3)
        handles, labels = axs[2, 0].get_legend_handles_labels()
        h0, l0 = axs[0, 0].get_legend_handles_labels()
        handles, labels = h0[:1] + handles, l0[:1] + labels
        fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=9)
        fig.suptitle(f"{s}, {g} gains, seed {seed0}")
        p = out_dir / f"trajectories_{g}_{s}.png"
        fig.savefig(p, dpi=100)
        figs.append(
            (
                f"{s}, {g} gains, seed {seed0}: trajectories against odometry (top) and ground "
                "truth (middle), and the true position error over time (bottom, 5 cm band "
                "dashed); one column per disturbance",
                p,
            )
        )
    for (g, s, d), logs in sorted(ex.items()):
        if d != "nominal" and any(k[2] == "nominal" for k in ex):
            continue
        if "hybrid" not in logs:
            continue
        cols, meta = read_log(logs["hybrid"])
        fig = plot_log(cols, meta, title=f"hybrid, {s}, {d}, {g} gains, seed {seed0}")
        p = out_dir / f"hybrid_gains_{g}_{s}_{d}.png"
        fig.savefig(p, dpi=90)
        figs.append((f"hybrid on the {s} ({d}, {g} gains): the paper's Fig. 9 panels", p))
    return figs


def _envelope_grid(
    agg: Aggregate, g: str, mk: str
) -> dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]:
    """(path, heading) -> (mean difference, significant) over (speed, offset)."""
    nv, ny = len(ENVELOPE_SPEEDS_M_S), len(ENVELOPE_OFFSETS_M)
    out: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] = {}
    for path in SCENARIO_NAMES:
        for h in ENVELOPE_HEADINGS_DEG:
            out[(path, h)] = (np.full((nv, ny), np.nan), np.zeros((nv, ny), dtype=bool))
    for pr in agg.paired:
        if pr.gains != g or pr.metric != mk or (pr.a, pr.b) != ("pid", "hybrid"):
            continue
        c = _cell_from_key(pr)
        if c is None or (c.path, c.heading_deg) not in out:
            continue
        i = _index(ENVELOPE_SPEEDS_M_S, c.speed_m_s)
        j = _index(ENVELOPE_OFFSETS_M, c.offset_m)
        if i is None or j is None:
            continue
        val, sig = out[(c.path, c.heading_deg)]
        val[i, j] = pr.stats.mean_diff
        lo, hi = pr.stats.ci_t
        sig[i, j] = bool(math.isfinite(lo) and (lo > 0 or hi < 0))
    return out


def _num(x: float) -> str:
    """A cell's value, signed, 2-3 significant digits, never in exponent notation."""
    a = abs(x)
    if a >= 10:
        return f"{x:+.0f}"
    if a >= 1:
        return f"{x:+.1f}"
    if a >= 0.01:
        return f"{x:+.2f}"
    return "0" if a == 0 else f"{x:+.3f}"


def _index(values: tuple[float, ...], v: float) -> int | None:
    for i, x in enumerate(values):
        if abs(x - v) < 1e-6:
            return i
    return None


def _cell_from_key(pr: PairedRow) -> Cell | None:
    """The envelope cell of a pair's scenario key (``envelope-<path>-v<m/s>-y<m>-h<deg>``)."""
    if scenario_set_of(pr.scenario) != "envelope":
        return None
    try:
        _, path, v, y, h = pr.scenario.split("-")
        return Cell(path, float(v[1:]), float(y[1:]), int(h[1:]))
    except ValueError:
        return None


def envelope_figures(agg: Aggregate, out_dir: Path) -> list[tuple[str, Path]]:
    """Heat-maps of hybrid − PID over the envelope grid, one figure per metric."""
    from matplotlib.colors import TwoSlopeNorm  # noqa: PLC0415
    from matplotlib.patches import Patch, Rectangle  # noqa: PLC0415

    cells = agg.cells_of("envelope")
    if not cells:
        return []
    gains = {c.key.gains for c in cells}
    g = "tuned" if "tuned" in gains else min(gains)
    n_seeds = max(len(c.seeds) for c in cells)
    figs: list[tuple[str, Path]] = []
    held = {(c.path, c.heading_deg, c.speed_m_s, c.offset_m): t for t, c in TUNING_CELLS.items()}
    for mk, (title, unit) in HEATMAP_METRICS.items():
        grid = _envelope_grid(agg, g, mk)
        vals = np.concatenate([v.ravel() for v, _ in grid.values()])
        if not np.isfinite(vals).any():
            continue
        # a robust colour scale: one cell where a controller never settles must not wash out
        # the rest (cells beyond it saturate; the colour bar's arrows say so)
        finite = np.abs(vals[np.isfinite(vals)])
        vmax = float(np.quantile(finite, 0.95)) or float(finite.max()) or 1.0
        norm = TwoSlopeNorm(vcenter=0.0, vmin=-vmax, vmax=vmax)
        fig = _figure(figsize=(12.5, 8.0), layout="constrained")
        axs = fig.subplots(len(SCENARIO_NAMES), len(ENVELOPE_HEADINGS_DEG), squeeze=False)
        im = None
        for r, path in enumerate(SCENARIO_NAMES):
            for k, h in enumerate(ENVELOPE_HEADINGS_DEG):
                ax: Axes = axs[r, k]
                val, sig = grid[(path, h)]
                im = ax.imshow(val, cmap="RdBu_r", norm=norm, origin="lower", aspect="auto")
                ax.set_xticks(
                    range(len(ENVELOPE_OFFSETS_M)), [f"{y:g}" for y in ENVELOPE_OFFSETS_M]
                )
                ax.set_yticks(
                    range(len(ENVELOPE_SPEEDS_M_S)), [f"{v:g}" for v in ENVELOPE_SPEEDS_M_S]
                )
                ax.set(
                    xlabel="lateral start offset [m]",
                    ylabel="path speed [m/s]",
                    title=f"{path}, heading offset {h}°",
                )
                for i, v in enumerate(ENVELOPE_SPEEDS_M_S):
                    for j, y in enumerate(ENVELOPE_OFFSETS_M):
                        t = held.get((path, h, v, y))
                        if t is not None:
                            box = Rectangle(
                                (j - 0.5, i - 0.5), 1, 1, fc="0.85", ec="0.4", hatch="///", lw=0.5
                            )
                            ax.add_patch(box)
                            ax.text(j, i, t, ha="center", va="center", fontsize=8, weight="bold")
                            continue
                        x = val[i, j]
                        if not math.isfinite(x):
                            continue
                        if sig[i, j]:
                            frame = Rectangle(
                                (j - 0.46, i - 0.46), 0.92, 0.92, fill=False, ec="black", lw=1.6
                            )
                            ax.add_patch(frame)
                        dark = abs(x) > 0.6 * vmax
                        ax.text(j, i, _num(x), ha="center", va="center", fontsize=7,
                                color="white" if dark else "black")  # fmt: skip
        if im is not None:
            cb = fig.colorbar(im, ax=axs, shrink=0.8, location="right", extend="both")
            cb.set_label(f"hybrid − PID, {title} [{unit}]\n(blue: hybrid lower, red: PID lower)")
        fig.legend(
            handles=[
                Patch(
                    facecolor="white",
                    edgecolor="black",
                    lw=1.6,
                    label="95 % CI of the paired difference excludes 0",
                ),
                Patch(
                    facecolor="0.85", edgecolor="0.4", hatch="///", label="tuning cell (held out)"
                ),
            ],
            loc="outside lower center",
            ncol=2,
        )
        fig.suptitle(
            f"Envelope: hybrid − PID, {title}, ground truth ({g} gains, paired over "
            f"{n_seeds} seeds)"
        )
        p = out_dir / f"envelope_{mk}.png"
        fig.savefig(p, dpi=100)
        figs.append(
            (
                f"Envelope: hybrid − PID of the {title} [{unit}] against ground truth, mean "
                f"over {n_seeds} seeds per cell; framed cells: the paired 95 % t interval "
                "excludes 0; hatched: tuning cells T1–T4 (not evaluated)",
                p,
            )
        )
    return figs


def varied_figures(agg: Aggregate, out_dir: Path) -> list[tuple[str, Path]]:
    """Violins of the paired differences (each controller − PID, hybrid − FLC) per metric on
    the varied robots."""
    rows = [p for p in agg.paired if scenario_set_of(p.scenario) == "varied"]
    if not rows:
        return []
    gains = {p.gains for p in rows}
    g = "tuned" if "tuned" in gains else min(gains)
    scen = sorted({p.scenario for p in rows if p.gains == g})
    comps = list(dict.fromkeys((p.a, p.b) for p in rows))
    fig = _figure(figsize=(3.4 * len(VIOLIN_METRICS) + 0.5, 3.8 * len(scen) + 0.6),
                  layout="constrained")  # fmt: skip
    axs = fig.subplots(len(scen), len(VIOLIN_METRICS), squeeze=False)
    n_max = 0
    for r, s in enumerate(scen):
        for k, (mk, (label, unit)) in enumerate(VIOLIN_METRICS.items()):
            ax: Axes = axs[r, k]
            data, names, cols, marks = [], [], [], []
            for a, b in comps:
                pr = agg.pair(g, s, rows[0].disturbance, a, b, mk)
                if pr is None:
                    continue
                d = np.array([v for v in pr.diffs.values() if math.isfinite(v)])
                if len(d) == 0:
                    continue
                data.append(d)
                names.append(f"{ctrl_label(b)}\n− {ctrl_label(a)}")
                cols.append(style(b)[0])
                marks.append(style(b)[2])
                n_max = max(n_max, len(d))
            if not data:
                ax.set_visible(False)
                continue
            pos = np.arange(1, len(data) + 1)
            parts = ax.violinplot(data, positions=pos, showmedians=True, widths=0.8)
            for line in ("cmedians", "cmins", "cmaxes", "cbars"):
                parts[line].set_color("0.25")
            bodies: list[Any] = list(parts["bodies"])  # type: ignore[call-overload]
            for body, c in zip(bodies, cols, strict=True):
                body.set_facecolor(c)
                body.set_alpha(0.35)
            rng = np.random.default_rng(0)
            for x, d, c, mkr in zip(pos, data, cols, marks, strict=True):
                jitter = x + rng.uniform(-0.12, 0.12, len(d))
                ax.plot(jitter, d, mkr, color=c, ms=3.5, alpha=0.8, ls="none")
            ax.axhline(0.0, color="0.3", lw=0.8, ls=(0, (4, 2)))
            ax.set_xticks(pos, names, fontsize=8)
            ax.set(ylabel=f"paired difference [{unit}]")
            if r == 0:
                ax.set_title(label, fontsize=10)
            if k == 0:
                ax.set_ylabel(f"{s.removeprefix('varied-')}\npaired difference [{unit}]")
            ax.grid(axis="y", alpha=0.3)
    fig.suptitle(
        f"Varied robots ({g} gains, ground truth): per seed, the first-named controller's "
        "metric minus the second's (below 0: the first is lower)"
    )
    p = out_dir / "varied_violins.png"
    fig.savefig(p, dpi=100)
    return [
        (
            f"Varied robots: the paired differences per seed (n = {n_max}) of each controller "
            "against PID (and the hybrid against the FLC), per metric, ground truth; points are "
            "the seeds, the bar the median, the dashed line 0",
            p,
        )
    ]


def write_figures(
    agg: Aggregate, results: list[RunResult], out_dir: Path
) -> list[tuple[str, Path]]:
    """Every figure of the report.

    Returns
    -------
    list of (caption, path)
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = trajectory_figures(results, out_dir)
    figs += envelope_figures(agg, out_dir)
    figs += varied_figures(agg, out_dir)
    return figs
