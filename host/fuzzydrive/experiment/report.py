"""The experiment's report: ``report.md`` (tables, conclusion, figures) and ``results.json``.

Aggregation is `fuzzydrive.experiment.aggregate`, the tables `fuzzydrive.experiment.tables`,
the figures `fuzzydrive.experiment.figures`; their public names are importable from here too.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from fuzzydrive.experiment.aggregate import (
    PAPER_TABLE6,
    PRACTICAL_MARGIN_CM,
    aggregate,
    classify,
    conclusion,
    json_clean,
    simultaneous_ci,
)
from fuzzydrive.experiment.figures import write_figures
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.experiment.tables import TABLE_HEADER, markdown_table, table_rows, text_table

__all__ = [
    "PAPER_TABLE6",
    "PRACTICAL_MARGIN_CM",
    "TABLE_HEADER",
    "aggregate",
    "classify",
    "conclusion",
    "json_clean",
    "markdown_table",
    "simultaneous_ci",
    "table_rows",
    "text_table",
    "write_figures",
    "write_report",
]


def write_report(
    agg: dict[str, Any], results: list[RunResult], out_dir: Path, title: str = ""
) -> Path:
    """Write ``out_dir/report.md`` (tables, conclusion, figures) and ``results.json``."""

    out_dir.mkdir(parents=True, exist_ok=True)
    figs = write_figures(results, out_dir / "figures")
    cfg = agg["config"]
    lines = [f"# {title or 'fuzzydrive experiment: the paper’s Table 6 comparison, re-run'}", ""]
    lines += [
        f"Command: `{cfg.get('command', '')}`",
        "",
        f"Scenarios: {'; '.join(cfg.get('scenarios', []))}. Seeds: {cfg.get('seeds')}. "
        f"Settling band {100 * cfg.get('band_m', 0.05):g} cm. Runs: {agg['runs']} "
        f"({agg['failed_runs']} failed). Metric definitions: docs/experiments.md.",
        "",
        "## Conclusion (generated from the numbers)",
        "",
    ]
    lines += [f"- {c}" for c in agg["conclusion"]]
    lines.append("")
    gains = sorted({c["gains"] for c in agg["cells"]})
    dists = sorted({c["disturbance"] for c in agg["cells"]})
    for g in gains:
        for d in dists:
            for src, what in (("odo", "against odometry"), ("gt", "against ground truth")):
                rows = table_rows(agg, g, d, src)
                if len(rows) <= 2:
                    continue
                lines += [f"## {g} gains, disturbance `{d}`, {what}", "", markdown_table(rows), ""]
    if agg["tuned_vs_default"]:
        lines += [
            "## Tuned − default gains (paired, average error, cm)",
            "",
            "| path | disturbance | controller | metric | tuned − default [95% CI] | p |",
            "|---|---|---|---|---|---|",
        ]
        for t in agg["tuned_vs_default"]:
            if not math.isfinite(t["mean_diff"]):
                continue
            lines.append(
                f"| {t['scenario']} | {t['disturbance']} | {t['controller']} | {t['metric']} | "
                f"{t['mean_diff']:+.2f} [{t['ci_t'][0]:+.2f}, {t['ci_t'][1]:+.2f}] | "
                f"{t['p_wilcoxon']:.2g} |"
            )
        lines.append("")
    lines += [
        "Execution time: "
        + ", ".join(
            f"{c}: {v['exec_us_mean'] / 1000:.3f} ms (worst {v['exec_us_worst'] / 1000:.3f} ms)"
            if v.get("exec_us_mean") is not None
            else f"{c}: {v['note']}"
            for c, v in agg["exec_time"].items()
        ),
        "",
        "## Figures",
        "",
    ]
    for cap, p in figs:
        lines += [f"![{cap}]({p.relative_to(out_dir).as_posix()})", "", f"*{cap}*", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out_dir / "results.json").write_text(
        json.dumps(json_clean(agg), indent=1, allow_nan=False) + "\n"
    )
    return path
