"""The experiment's tables: ours beside the paper's Table 6 (text and Markdown)."""

from __future__ import annotations

import math
from typing import Any

from fuzzydrive.experiment.aggregate import (
    PAPER_TABLE6,
    TABLE_ROWS,
    TICK_US,
    find_cell,
    find_pair,
    paper_improvement,
)


def _ms(cell: dict[str, Any] | None, mk: str, sd: bool = True) -> str:
    failed = f" ({cell['failed']} failed)" if cell is not None and cell.get("failed") else ""
    if cell is None or mk not in cell["metrics"]:
        return "–" + failed
    m = cell["metrics"][mk]
    missing = "unsettled" if mk.endswith("settling_time_s") else "missing"
    if m["n"] == 0:
        return ("never" if m["n_missing"] else "–") + failed
    std = m["std"]
    if not sd:
        txt = f"{m['mean']:.2f}"
    elif std is None or not math.isfinite(std):
        txt = f"{m['mean']:.2f} (n = {m['n']})"  # one run: no spread to show
    else:
        txt = f"{m['mean']:.2f} ± {std:.2f}"
    if m["n_missing"]:
        txt += f" ({m['n_missing']} {missing})"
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


def table_rows(agg: dict[str, Any], gains: str, dist: str, src: str = "odo") -> list[list[str]]:
    """Rows of the side-by-side table for one gain set and disturbance (``src``: odo or gt)."""
    rows: list[list[str]] = []
    for s, m, label in TABLE_ROWS:
        mk = f"{src}_{m}"
        cells = {c: find_cell(agg, gains, s, dist, c) for c in ("pid", "flc", "hybrid")}
        if all(c is None or mk not in c["metrics"] for c in cells.values()):
            continue
        mean: dict[str, float] = {}
        for c, cell in cells.items():
            ok = cell is not None and mk in cell["metrics"]
            mean[c] = float(cell["metrics"][mk]["mean"]) if cell is not None and ok else math.nan
        p = find_pair(agg, gains, s, dist, "pid", "hybrid", mk)
        diff = (
            f"{p['mean_diff']:+.2f} [{p['ci_t'][0]:+.2f}, {p['ci_t'][1]:+.2f}] "
            f"p={p['p_wilcoxon']:.2g}"
            if p and math.isfinite(p["mean_diff"]) and math.isfinite(p["ci_t"][0])
            else "–"
        )
        pk = f"{s}.{m}"
        paper_impr = "–"
        if pk in PAPER_TABLE6:
            paper_impr = f"{paper_improvement(pk):.1f}"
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
    ex = agg["exec_time"]
    ours = []
    for c in ("pid", "flc", "hybrid"):
        v = ex.get(c, {}).get("exec_us_mean")
        ours.append("n/a" if v is None else f"{v / 1000:.3f}")
    rows.append(
        ["Computation", "Execution time (ms)", *ours, "–", "–"]
        + [_paper("exec_time_ms", c) for c in ("pid", "flc", "hybrid")]
        + ["-438"]
    )
    cpu = []
    for c in ("pid", "flc", "hybrid"):
        v = ex.get(c, {}).get("exec_us_mean")
        cpu.append("n/a" if v is None else f"{100.0 * v / TICK_US:.1f}")
    rows.append(
        ["Computation", "CPU usage (%)", *cpu, "–", "–"]
        + [_paper("cpu_percent", c) for c in ("pid", "flc", "hybrid")]
        + ["-220"]
    )
    return rows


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


#: Practical margin [cm]: differences smaller than this are "practically equal" even when
#: statistically detectable. 0.1 cm = 1 mm, about one encoder count of travel (0.742 mm).
