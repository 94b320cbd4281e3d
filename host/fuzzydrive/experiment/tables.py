"""The experiment's tables: ours beside the paper's Table 6 (text and Markdown)."""

from __future__ import annotations

import math

from fuzzydrive.experiment.aggregate import (
    PAPER_TABLE6,
    TABLE_ROWS,
    TICK_US,
    Aggregate,
    Cell,
    ctrl_label,
    paper_improvement,
)


def _ms(cell: Cell | None, mk: str, sd: bool = True) -> str:
    failed = f" ({cell.failed} failed)" if cell is not None and cell.failed else ""
    if cell is None or mk not in cell.metrics:
        return "–" + failed
    m = cell.metrics[mk]
    missing = "unsettled" if mk.endswith("settling_time_s") else "missing"
    if m.n == 0:
        return ("never" if m.n_missing else "–") + failed
    std = m.std
    if not sd:
        txt = f"{m.mean:.2f}"
    elif not math.isfinite(std):
        txt = f"{m.mean:.2f} (n = {m.n})"  # one run: no spread to show
    else:
        txt = f"{m.mean:.2f} ± {std:.2f}"
    if m.n_missing:
        txt += f" ({m.n_missing} {missing})"
    return txt + failed


def _paper(key: str, c: str) -> str:
    row = PAPER_TABLE6.get(key)
    if row is None:
        return "–"
    v = row[c]
    sd = row.get("sd")
    if sd is not None:
        return f"{v} ± {sd[('pid', 'flc', 'hybrid').index(c)]}"
    return f"{v}"


def _impr(a: float, b: float) -> str:
    if not (math.isfinite(a) and math.isfinite(b)) or a == 0:
        return "–"
    return f"{100.0 * (a - b) / a:.1f}"


def table_rows(agg: Aggregate, gains: str, dist: str, src: str = "odo") -> list[list[str]]:
    """Rows of the side-by-side table of the paper's paths for one gain set and disturbance
    (``src``: odo or gt)."""
    rows: list[list[str]] = []
    for s, m, label in TABLE_ROWS:
        mk = f"{src}_{m}"
        cells = {c: agg.cell(gains, s, dist, c) for c in ("pid", "flc", "hybrid")}
        if all(c is None or mk not in c.metrics for c in cells.values()):
            continue
        mean: dict[str, float] = {}
        for c, cell in cells.items():
            mean[c] = cell.metrics[mk].mean if cell is not None and mk in cell.metrics else math.nan
        pr = agg.pair(gains, s, dist, "pid", "hybrid", mk)
        p = pr.stats if pr is not None else None
        diff = (
            f"{p.mean_diff:+.2f} [{p.ci_t[0]:+.2f}, {p.ci_t[1]:+.2f}] p={p.p_wilcoxon:.2g}"
            if p is not None and math.isfinite(p.mean_diff) and math.isfinite(p.ci_t[0])
            else "–"
        )
        pk = f"{s}.{m}"
        paper_impr = f"{paper_improvement(pk):.1f}" if pk in PAPER_TABLE6 else "–"
        rows.append(
            [
                "Circle (1 m)" if s == "circle" else "Line (2 m)",
                label,
                _ms(cells["pid"], mk),
                _ms(cells["flc"], mk),
                _ms(cells["hybrid"], mk),
                _impr(mean["pid"], mean["hybrid"]),
                diff,
                _paper(pk, "pid"),
                _paper(pk, "flc"),
                _paper(pk, "hybrid"),
                paper_impr,
            ]
        )
    ex = agg.exec_time
    means = [ex[c].exec_us_mean if c in ex else None for c in ("pid", "flc", "hybrid")]
    ours = ["n/a" if v is None else f"{v / 1000:.3f}" for v in means]
    rows.append(
        ["Computation", "Execution time (ms)", *ours, "–", "–"]
        + [_paper("exec_time_ms", c) for c in ("pid", "flc", "hybrid")]
        + [f"{paper_improvement('exec_time_ms'):.0f}"]
    )
    cpu = ["n/a" if v is None else f"{100.0 * v / TICK_US:.1f}" for v in means]
    rows.append(
        ["Computation", "CPU usage (%)", *cpu, "–", "–"]
        + [_paper("cpu_percent", c) for c in ("pid", "flc", "hybrid")]
        + [f"{paper_improvement('cpu_percent'):.0f}"]
    )
    return rows


#: Controllers beyond the paper's three, reported beside the tuned PID (`baseline_rows`).
BASELINES = ("kanayama", "alg2")


def baseline_rows(
    agg: Aggregate, gains: str, dist: str, src: str = "odo"
) -> tuple[list[str], list[list[str]]]:
    """The baselines a reviewer asks for beside PID: header and rows (empty: none was run).

    Each row: path, metric, PID, then per baseline its mean ± sd and its paired difference to
    PID with the 95 % t CI (b − PID: positive = worse than PID for an error)."""
    present = [b for b in BASELINES if any(c.key.controller == b for c in agg.cells_of("paper"))]
    header = ["Path", "Metric", "PID"]
    for b in present:
        header += [ctrl_label(b), f"{ctrl_label(b)} − PID [95% CI]"]
    rows: list[list[str]] = []
    if not present:
        return header, rows
    for s, m, label in TABLE_ROWS:
        mk = f"{src}_{m}"
        pid = agg.cell(gains, s, dist, "pid")
        row = ["Circle (1 m)" if s == "circle" else "Line (2 m)", label, _ms(pid, mk)]
        for b in present:
            pr = agg.pair(gains, s, dist, "pid", b, mk)
            p = pr.stats if pr is not None else None
            row += [
                _ms(agg.cell(gains, s, dist, b), mk),
                f"{p.mean_diff:+.2f} [{p.ci_t[0]:+.2f}, {p.ci_t[1]:+.2f}]"
                if p is not None and math.isfinite(p.mean_diff) and math.isfinite(p.ci_t[0])
                else "–",
            ]
        if any(x != "–" for x in row[2:]):
            rows.append(row)
    return header, rows


TABLE_HEADER = [
    "Path",
    "Metric",
    "PID",
    "FLC",
    "Hybrid",
    "Impr. %",
    "Hybrid − PID [95% CI] (Wilcoxon p)",
    "paper PID",
    "paper FLC",
    "paper Hybrid",
    "paper impr. %",
]


def markdown_table(rows: list[list[str]], header: list[str] | None = None) -> str:
    header = header or TABLE_HEADER
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def text_table(rows: list[list[str]], header: list[str] | None = None) -> str:
    header = header or TABLE_HEADER
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*["-" * w for w in widths])]
    lines += [fmt.format(*r) for r in rows]
    return "\n".join(lines)


#: The transient / steady-state table's rows: (metric, label, phase).
PHASE_ROWS: tuple[tuple[str, str, str], ...] = (
    ("iae_transient_cm_s", "IAE until settled (cm·s)", "transient"),
    ("overshoot_path_cm", "Overshoot (cm)", "transient"),
    ("settling_time_s", "Settling time (s)", "transient"),
    ("steady_xte_mean_cm", "Cross-track error after settling, mean (cm)", "steady"),
    ("steady_xte_rms_cm", "Cross-track error after settling, RMS (cm)", "steady"),
    ("avg_error_cm", "Average error (cm)", "composite"),
)


def phase_table(
    agg: Aggregate, gains: str, scenario: str, dist: str, src: str = "gt"
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the transient / steady-state table of one scenario: every
    controller's mean ± std, and each controller − PID (paired, 95 % t)."""
    ctrls = agg.controllers
    others = [c for c in ctrls if c != "pid"] if "pid" in ctrls else []
    header = ["Phase", "Metric", *(ctrl_label(c) for c in ctrls)]
    header += [f"{ctrl_label(c)} − PID [95% CI]" for c in others]
    rows: list[list[str]] = []
    for m, label, phase in PHASE_ROWS:
        mk = f"{src}_{m}"
        cells = [agg.cell(gains, scenario, dist, c) for c in ctrls]
        if all(c is None or mk not in c.metrics for c in cells):
            continue
        row = [phase, label, *(_ms(c, mk) for c in cells)]
        for c in others:
            pr = agg.pair(gains, scenario, dist, "pid", c, mk)
            p = pr.stats if pr is not None else None
            row.append(
                f"{p.mean_diff:+.2f} [{p.ci_t[0]:+.2f}, {p.ci_t[1]:+.2f}]"
                if p is not None and math.isfinite(p.mean_diff) and math.isfinite(p.ci_t[0])
                else "–"
            )
        rows.append(row)
    return header, rows
