"""The experiment's report: ``report.md`` (tables, conclusion, figures) and ``results.json``.

Aggregation is `fuzzydrive.experiment.aggregate`, the tables `fuzzydrive.experiment.tables`,
the figures `fuzzydrive.experiment.figures`; their public names are importable from here too.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from fuzzydrive.experiment.aggregate import (
    PAPER_TABLE6,
    PRACTICAL_MARGIN_CM,
    Aggregate,
    aggregate,
    classify,
    conclusion,
    json_clean,
    simultaneous_ci,
)
from fuzzydrive.experiment.figures import write_figures
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.experiment.tables import (
    TABLE_HEADER,
    baseline_rows,
    markdown_table,
    phase_table,
    table_rows,
    text_table,
)

__all__ = [
    "PAPER_TABLE6",
    "PRACTICAL_MARGIN_CM",
    "TABLE_HEADER",
    "Aggregate",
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
    agg: Aggregate,
    results: list[RunResult],
    out_dir: Path,
    title: str = "",
    extra: tuple[list[str], list[tuple[str, Path]]] | None = None,
) -> Path:
    """Write ``out_dir/report.md`` (tables, conclusion, figures) and ``results.json``.

    ``extra``: a section of another scenario (Markdown lines, figures), e.g.
    `fuzzydrive.experiment.pose.pose_section`.
    """

    out_dir.mkdir(parents=True, exist_ok=True)
    figs = write_figures(agg, results, out_dir / "figures")
    extra_lines, extra_figs = extra or ([], [])
    figs = [*figs, *extra_figs]
    cfg = agg.config
    lines = [f"# {title or 'fuzzydrive experiment: the paper’s Table 6 comparison, re-run'}", ""]
    sets = cfg.get("scenario_sets") or {}
    lines += [
        f"Command: `{cfg.get('command', '')}`",
        "",
        "Scenario sets: " + ("; ".join(f"**{k}**: {v}" for k, v in sets.items()) or "–") + ".",
        "",
        f"Paths of the paper: {'; '.join(cfg.get('scenarios', [])) or '–'}. Seeds: "
        f"{_seed_text(cfg.get('seeds') or [])}. Settling band {100 * cfg.get('band_m', 0.05):g} "
        f"cm. Common limits for every controller: {_limits_text(cfg.get('constraints') or {})}. "
        f"Runs: {agg.runs} ({agg.failed_runs} failed)"
        + (f", {agg.wall_time_s:.0f} s" if agg.wall_time_s is not None else "")
        + ". Metric definitions: docs/experiments.md.",
        "",
        "## Conclusion (generated from the numbers)",
        "",
    ]
    lines += [f"- {c}" for c in agg.conclusion]
    lines.append("")
    paper = agg.cells_of("paper")
    gains = sorted({c.key.gains for c in paper})
    dists = sorted({c.key.disturbance for c in paper})
    for g in gains:
        for d in dists:
            for src, what in (("odo", "against odometry"), ("gt", "against ground truth")):
                rows = table_rows(agg, g, d, src)
                if len(rows) <= 2:
                    continue
                lines += [f"## {g} gains, disturbance `{d}`, {what}", "", markdown_table(rows), ""]
                header, base = baseline_rows(agg, g, d, src)
                if base:
                    lines += [
                        f"Baselines beside PID ({g} gains, `{d}`, {what}): Kanayama's "
                        "speed-scheduled lateral gain, and the paper's literal Algorithm 2 "
                        "(fuzzy-scheduled wheel PIs, no outer lateral loop: it cannot remove "
                        "a start offset).",
                        "",
                        markdown_table(base, header),
                        "",
                    ]
    lines += _phase_tables(agg)
    if agg.tuned_vs_default:
        lines += [
            "## Tuned − default gains (paired, average error, cm)",
            "",
            "| path | disturbance | controller | metric | tuned − default [95% CI] | p |",
            "|---|---|---|---|---|---|",
        ]
        for t in agg.tuned_vs_default:
            p = t.stats
            if not math.isfinite(p.mean_diff):
                continue
            lines.append(
                f"| {t.scenario} | {t.disturbance} | {t.controller} | {t.metric} | "
                f"{p.mean_diff:+.2f} [{p.ci_t[0]:+.2f}, {p.ci_t[1]:+.2f}] | "
                f"{p.p_wilcoxon:.2g} |"
            )
        lines.append("")
    lines += [
        "Execution time: "
        + ", ".join(
            f"{c}: {v.exec_us_mean / 1000:.3f} ms (worst {(v.exec_us_worst or 0) / 1000:.3f} ms)"
            if v.exec_us_mean is not None
            else f"{c}: {v.note}"
            for c, v in agg.exec_time.items()
        ),
        "",
    ]
    lines += extra_lines
    lines += [
        "## Figures",
        "",
    ]
    for cap, fp in figs:
        lines += [f"![{cap}]({fp.relative_to(out_dir).as_posix()})", "", f"*{cap}*", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out_dir / "results.json").write_text(
        json.dumps(json_clean(agg.to_json()), indent=1, allow_nan=False) + "\n"
    )
    return path


def _seed_text(seeds: list[int]) -> str:
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}–{seeds[-1]}"
    return str(seeds)


def _limits_text(limits: dict[str, int]) -> str:
    if not limits:
        return "the firmware defaults"
    units = {
        "accel_max": ("accel_max", 1e-3, "m/s²"),
        "omega_rate_max": ("omega_rate_max", 1e-3, "rad/s²"),
    }
    return (
        ", ".join(
            f"{units[k][0]} = {v * units[k][1]:.2f} {units[k][2]}" if k in units else f"{k} = {v}"
            for k, v in limits.items()
        )
        + " (from the tyres' friction: traction_limits)"
    )


def _phase_tables(agg: Aggregate) -> list[str]:
    """Transient / steady-state tables of the paper's paths and the varied robots."""
    lines: list[str] = []
    for set_name, what in (("paper", "the paper's paths"), ("varied", "varied robots")):
        cells = agg.cells_of(set_name)
        for g, s, d in sorted({(c.key.gains, c.key.scenario, c.key.disturbance) for c in cells}):
            header, rows = phase_table(agg, g, s, d, "gt")
            if not rows:
                continue
            lines += [
                f"## Transient and steady state: {what}, `{s}`, {g} gains, `{d}`, against "
                "ground truth",
                "",
                markdown_table(rows, header),
                "",
            ]
    return lines
