"""The experiment's figures: example trajectories and the hybrid's scheduled gains."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from fuzzydrive.experiment.aggregate import CTRL_LABEL
from fuzzydrive.experiment.metrics import window
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.session.logfile import read_log
from fuzzydrive.session.logplot import plot_log


def _example_logs(results: list[RunResult]) -> dict[tuple[str, str, str], dict[str, Path]]:
    """For each (gains, scenario, disturbance): the lowest seed's log per controller."""
    out: dict[tuple[str, str, str], dict[str, Path]] = defaultdict(dict)
    seed0 = min((r.spec.seed for r in results), default=0)
    for r in results:
        if r.spec.seed == seed0 and r.ok:
            g, s, d, c = r.spec.key()
            out[(g, s, d)][c] = r.spec.log_path
    return out


def write_figures(results: list[RunResult], out_dir: Path) -> list[tuple[str, Path]]:
    """Trajectories overlaid per controller, error over time, and the hybrid's gains.

    Returns
    -------
    list of (caption, path)
    """
    # matplotlib only when a figure is drawn (about a second of start-up otherwise)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # noqa: PLC0415

    out_dir.mkdir(parents=True, exist_ok=True)
    figs: list[tuple[str, Path]] = []
    ex = _example_logs(results)
    seed0 = min((r.spec.seed for r in results), default=0)
    by_gs: dict[tuple[str, str], list[str]] = defaultdict(list)
    for g, s, d in sorted(ex):
        by_gs[(g, s)].append(d)
    colors = {"pid": "C0", "flc": "C2", "hybrid": "C3"}
    for (g, s), dists in sorted(by_gs.items()):
        n = len(dists)
        fig = Figure(figsize=(4.2 * n, 8), layout="constrained")
        axs = fig.subplots(2, n, squeeze=False)
        for j, d in enumerate(dists):
            a, b = axs[0, j], axs[1, j]
            ref_done = False
            for c, path in sorted(ex[(g, s, d)].items()):
                cols, meta = read_log(path)
                w = window(cols, meta)
                if not ref_done:
                    a.plot(w.ref_x, w.ref_y, "k--", lw=1.0, label="reference")
                    ref_done = True
                lab = CTRL_LABEL.get(c, c)
                a.plot(w.x, w.y, color=colors.get(c), lw=1.0, label=f"{lab} odometry")
                eo = 100 * np.hypot(w.x - w.ref_x, w.y - w.ref_y)
                b.plot(w.t, eo, color=colors.get(c), lw=1.0, label=f"{lab} odometry")
                if w.gt_x is not None and w.gt_y is not None:
                    a.plot(
                        w.gt_x, w.gt_y, color=colors.get(c), lw=0.8, ls=":", label=f"{lab} truth"
                    )
                    eg = 100 * np.hypot(w.gt_x - w.ref_x, w.gt_y - w.ref_y)
                    b.plot(w.t, eg, color=colors.get(c), lw=0.8, ls=":", label=f"{lab} truth")
            a.set_aspect("equal", adjustable="datalim")
            a.set(title=f"{s}, {d} ({g} gains, seed {seed0})", xlabel="x [m]", ylabel="y [m]")
            b.axhline(5.0, color="0.6", lw=0.8, ls="--")
            b.set(xlabel="t [s]", ylabel="position error [cm]", title="error to the reference")
            if j == 0:
                a.legend(fontsize=7, loc="best")
                b.legend(fontsize=7, loc="best")
        p = out_dir / f"trajectories_{g}_{s}.png"
        fig.savefig(p, dpi=100)
        figs.append(
            (
                f"{s}, {g} gains: trajectories (solid odometry, dotted ground truth) and the "
                "position error over time (5 cm band dashed)",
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
