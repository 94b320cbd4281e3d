"""Experiment runs aggregated: per-cell summaries over seeds, paired comparisons, the
conclusion, and the paper's Table 6 for reference.

The conclusion is generated from the numbers: for each path, disturbance and gain set, the
paired difference hybrid − PID of the average error (odometry and truth) with its 95 % t
interval decides between "hybrid better", "PID better" and "no significant difference".
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from fuzzydrive.experiment.metrics import METRIC_NAMES
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.experiment.scenarios import scenario_set_of
from fuzzydrive.experiment.stats import Paired, Summary, paired, summarize

#: The paper's Table 6 (PID, FLC only, Hybrid, improvement %); None: not given.
PAPER_TABLE6: dict[str, dict[str, Any]] = {
    "circle.avg_error_cm": {"pid": 12.8, "flc": 9.4, "hybrid": 7.2, "sd": (2.3, 1.8, 1.1)},
    "circle.max_error_cm": {"pid": 18.5, "flc": 14.2, "hybrid": 10.3},
    "circle.rms_error_cm": {"pid": 13.6, "flc": 10.1, "hybrid": 7.8},
    "circle.settling_time_s": {"pid": 3.2, "flc": 2.6, "hybrid": 2.2},
    "circle.steady_state_error_cm": {"pid": 8.5, "flc": 2.4, "hybrid": 0.9},
    "line.avg_error_cm": {"pid": 6.3, "flc": 4.8, "hybrid": 3.1, "sd": (1.5, 1.2, 0.8)},
    "line.angular_dev_deg": {"pid": 4.2, "flc": 2.8, "hybrid": 1.6},
    "exec_time_ms": {"pid": 2.1, "flc": 8.7, "hybrid": 11.3},
    "cpu_percent": {"pid": 15, "flc": 42, "hybrid": 48},
}
#: Rows of the printed table: (scenario, metric, label).
TABLE_ROWS: tuple[tuple[str, str, str], ...] = (
    ("circle", "avg_error_cm", "Average error (cm)"),
    ("circle", "max_error_cm", "Max error (cm)"),
    ("circle", "rms_error_cm", "RMS error (cm)"),
    ("circle", "settling_time_s", "Settling time (s)"),
    ("circle", "steady_state_error_cm", "Steady-state error (cm)"),
    ("circle", "path_dist_avg_cm", "Distance to path, avg (cm)"),
    ("line", "avg_error_cm", "Average error (cm)"),
    ("line", "angular_dev_deg", "Angular deviation (deg)"),
    ("line", "path_dist_avg_cm", "Distance to path, avg (cm)"),
)
#: Display names, in display order (a controller not listed shows its name in capitals).
CTRL_LABEL = {
    "pid": "PID",
    "flc": "FLC",
    "hybrid": "Hybrid",
    "kanayama": "Kanayama",
    "alg2": "Alg. 2",
}


def ctrl_label(c: str) -> str:
    return CTRL_LABEL.get(c, c.upper())


#: Metrics that get paired comparisons (odo_/gt_ prefixed).
PAIRED_METRICS = (
    "avg_error_cm",
    "max_error_cm",
    "rms_error_cm",
    "settling_time_s",
    "steady_state_error_cm",
    "angular_dev_deg",
    "path_dist_avg_cm",
    "iae_transient_cm_s",
    "overshoot_path_cm",
    "steady_xte_mean_cm",
    "steady_xte_rms_cm",
)
#: The envelope's cells are many: only these metrics are compared there (its figures and
#: conclusion, and the composite average error).
ENVELOPE_PAIRED_METRICS = (
    "avg_error_cm",
    "settling_time_s",
    "iae_transient_cm_s",
    "overshoot_path_cm",
    "steady_xte_mean_cm",
)
#: One control period [µs] (50 Hz): CPU usage = mean tick execution time / period.
TICK_US = 20_000.0
NA_EXEC = "n/a in the SIL (the host build does not time itself): run --engine avr"


def json_clean(obj: Any) -> Any:
    """``obj`` with NaN/inf floats as None and tuples as lists (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_clean(v) for v in obj]
    if isinstance(obj, str | int | bool) or obj is None:
        return obj
    return str(obj)


def _f(v: float | None) -> float:
    return math.nan if v is None else float(v)


@dataclass(frozen=True, order=True)
class CellKey:
    """What a cell groups: gain set, scenario (`Scenario.key`), disturbance, controller."""

    gains: str
    scenario: str
    disturbance: str
    controller: str


@dataclass(frozen=True)
class Cell:
    """One cell's runs summarised over seeds.

    Attributes
    ----------
    key : CellKey
    runs, failed : int
        Runs planned, runs that failed (left out of the summaries).
    seeds : list of int
    metrics : dict
        Metric name (``odo_...``, ``gt_...``, ...) -> `Summary` over the runs that finished.
    """

    key: CellKey
    runs: int
    failed: int
    seeds: list[int]
    metrics: dict[str, Summary]

    @property
    def scenario_set(self) -> str:
        return scenario_set_of(self.key.scenario)

    def to_json(self) -> dict[str, Any]:
        return {
            **asdict(self.key),
            "runs": self.runs,
            "failed": self.failed,
            "seeds": list(self.seeds),
            "metrics": {k: v.as_dict() for k, v in self.metrics.items()},
        }


@dataclass(frozen=True)
class PairedRow:
    """The paired difference ``b - a`` of one metric within one (gains, scenario, disturbance).

    ``diffs`` maps each seed to its difference (the violins plot them).
    """

    gains: str
    scenario: str
    disturbance: str
    a: str
    b: str
    metric: str
    stats: Paired
    diffs: dict[int, float] = field(default_factory=dict)

    @property
    def verdict(self) -> str:
        return self.stats.verdict()

    def to_json(self) -> dict[str, Any]:
        return {
            "gains": self.gains,
            "scenario": self.scenario,
            "disturbance": self.disturbance,
            "a": self.a,
            "b": self.b,
            "metric": self.metric,
            **self.stats.as_dict(),
            "verdict": self.verdict,
        }


@dataclass(frozen=True)
class TunedVsDefault:
    """Tuned − default gains of one controller (paired over seeds)."""

    scenario: str
    disturbance: str
    controller: str
    metric: str
    stats: Paired

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "disturbance": self.disturbance,
            "controller": self.controller,
            "metric": self.metric,
            **self.stats.as_dict(),
        }


@dataclass(frozen=True)
class ExecTime:
    """The firmware's own tick execution time of one controller (None in the SIL)."""

    exec_us_mean: float | None
    exec_us_worst: float | None = None
    n: int = 0
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        if self.exec_us_mean is None:
            return {"exec_us_mean": None, "note": self.note}
        return {"exec_us_mean": self.exec_us_mean, "exec_us_worst": self.exec_us_worst, "n": self.n}


@dataclass
class Aggregate:
    """Every figure of an experiment (`aggregate`); `to_json` is the ``--json`` object."""

    config: dict[str, Any]
    cells: list[Cell]
    paired: list[PairedRow]
    tuned_vs_default: list[TunedVsDefault]
    exec_time: dict[str, ExecTime]
    failed_runs: int
    runs: int
    conclusion: list[str] = field(default_factory=list)
    wall_time_s: float | None = None

    def __post_init__(self) -> None:
        self._cells = {c.key: c for c in self.cells}
        self._pairs = {
            (p.gains, p.scenario, p.disturbance, p.a, p.b, p.metric): p for p in self.paired
        }

    def cell(self, g: str, s: str, d: str, c: str) -> Cell | None:
        """The cell of (gains, scenario key, disturbance, controller), or None."""
        return self._cells.get(CellKey(g, s, d, c))

    def pair(  # noqa: PLR0917
        self, g: str, s: str, d: str, a: str, b: str, mk: str
    ) -> PairedRow | None:
        """The paired comparison b − a of metric ``mk`` in (gains, scenario, disturbance)."""
        return self._pairs.get((g, s, d, a, b, mk))

    def cells_of(self, scenario_set: str) -> list[Cell]:
        return [c for c in self.cells if c.scenario_set == scenario_set]

    @property
    def controllers(self) -> list[str]:
        return sorted({c.key.controller for c in self.cells}, key=_ctrl_order)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "config": self.config,
            "cells": [c.to_json() for c in self.cells],
            "paired": [p.to_json() for p in self.paired],
            "tuned_vs_default": [t.to_json() for t in self.tuned_vs_default],
            "exec_time": {c: v.to_json() for c, v in self.exec_time.items()},
            "paper_table6": {
                k: {kk: (list(vv) if isinstance(vv, tuple) else vv) for kk, vv in v.items()}
                for k, v in PAPER_TABLE6.items()
            },
            "failed_runs": self.failed_runs,
            "runs": self.runs,
            "conclusion": self.conclusion,
        }
        if self.wall_time_s is not None:
            out["wall_time_s"] = self.wall_time_s
        return out


def _ctrl_order(c: str) -> tuple[int, str]:
    order = list(CTRL_LABEL)
    return (order.index(c) if c in order else len(order), c)


def pairs_for(controllers: list[str]) -> list[tuple[str, str]]:
    """The comparisons (a, b) to make, b − a: every controller against PID, and the hybrid
    against the FLC (the scheduling's own effect)."""
    out = [("pid", c) for c in sorted(controllers, key=_ctrl_order) if c != "pid"]
    if "pid" not in controllers:
        out = []
    if "flc" in controllers and "hybrid" in controllers:
        out.append(("flc", "hybrid"))
    return out


def aggregate(results: list[RunResult], config: dict[str, Any]) -> Aggregate:
    """Every figure of an experiment: per-cell summaries, paired comparisons (b − a per pair of
    controllers and metric, with t and bootstrap CIs and the Wilcoxon p), tuned − default,
    execution times and the conclusion."""
    by_cell: dict[CellKey, list[RunResult]] = defaultdict(list)
    for r in results:
        by_cell[CellKey(*r.spec.key())].append(r)
    metric_keys = (
        [f"odo_{m}" for m in METRIC_NAMES]
        + [f"gt_{m}" for m in METRIC_NAMES]
        + ["overshoot_cm", "omega_rate_rms", "exec_us_mean", "exec_us_max", "duration_s"]
    )
    cells = []
    for key in sorted(by_cell):
        rs = sorted(by_cell[key], key=lambda r: r.spec.seed)
        ms: dict[str, Summary] = {}
        for mk in metric_keys:
            # over the runs that finished: a failed run is counted in "failed", not as a
            # missing value (which the table calls "unsettled")
            got = [r.metrics.get(mk) for r in rs if r.ok]
            if all(v is None for v in got):
                continue
            ms[mk] = summarize(got)
        cells.append(Cell(key, len(rs), sum(not r.ok for r in rs), [r.spec.seed for r in rs], ms))

    def series(key: CellKey, mk: str) -> dict[int, float]:
        return {
            r.spec.seed: _f(r.metrics.get(mk)) if r.ok else math.nan for r in by_cell.get(key, [])
        }

    groups = sorted({(k.gains, k.scenario, k.disturbance) for k in by_cell})
    controllers = sorted({k.controller for k in by_cell})
    pair_rows = []
    for g, s, d in groups:
        bases = ENVELOPE_PAIRED_METRICS if scenario_set_of(s) == "envelope" else PAIRED_METRICS
        for a, b in pairs_for(controllers):
            for base in bases:
                for src in ("odo", "gt"):
                    mk = f"{src}_{base}"
                    sa = series(CellKey(g, s, d, a), mk)
                    sb = series(CellKey(g, s, d, b), mk)
                    seeds = sorted(set(sa) & set(sb))
                    if not seeds or all(math.isnan(sa[k]) for k in seeds):
                        continue
                    p = paired([sa[k] for k in seeds], [sb[k] for k in seeds])
                    diffs = {k: sb[k] - sa[k] for k in seeds}
                    pair_rows.append(PairedRow(g, s, d, a, b, mk, p, diffs))
    tvd = []
    gain_sets = sorted({k.gains for k in by_cell})
    if "default" in gain_sets and "tuned" in gain_sets:
        for _, s, d in [x for x in groups if x[0] == "tuned"]:
            for c in controllers:
                for mk in ("odo_avg_error_cm", "gt_avg_error_cm"):
                    sa = series(CellKey("default", s, d, c), mk)
                    sb = series(CellKey("tuned", s, d, c), mk)
                    seeds = sorted(set(sa) & set(sb))
                    if not seeds:
                        continue
                    p = paired([sa[k] for k in seeds], [sb[k] for k in seeds])
                    tvd.append(TunedVsDefault(s, d, c, mk, p))
    exec_rows: dict[str, ExecTime] = {}
    for c in sorted(controllers, key=_ctrl_order):
        mine = [r for r in results if r.spec.controller == c and r.ok]
        vals = [_f(r.metrics.get("exec_us_mean")) for r in mine]
        worst = [_f(r.metrics.get("exec_us_max")) for r in mine]
        finite = [v for v in vals if math.isfinite(v)]
        exec_rows[c] = (
            ExecTime(
                float(np.mean(finite)),
                float(max(w for w in worst if math.isfinite(w))),
                len(finite),
            )
            if finite
            else ExecTime(None, note=NA_EXEC)
        )
    out = Aggregate(
        config=config,
        cells=cells,
        paired=pair_rows,
        tuned_vs_default=tvd,
        exec_time=exec_rows,
        failed_runs=sum(not r.ok for r in results),
        runs=len(results),
    )
    out.conclusion = conclusion(out)
    return out


def paper_improvement(key: str) -> float:
    """The paper's hybrid-over-PID improvement of a Table 6 row [%], computed from its values
    (``circle.avg_error_cm``: (12.8 - 7.2) / 12.8 = 43.75 %)."""
    row = PAPER_TABLE6[key]
    pid, hybrid = float(row["pid"]), float(row["hybrid"])
    return 100.0 * (pid - hybrid) / pid


PRACTICAL_MARGIN_CM = 0.1


def simultaneous_ci(p: Paired, family: int, level: float = 0.95) -> tuple[float, float]:
    """The pair's t interval widened to a Bonferroni-simultaneous one over ``family`` cases.

    ``p.ci_t`` is a ``level`` Student-t interval of ``p.n`` differences; the returned one has
    level ``1 - (1 - level) / family`` (the same interval when ``family`` is 1).
    """
    lo, hi = p.ci_t
    n = int(p.n or 0)
    if family <= 1 or n < 2 or not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    # scipy here only when used (its submodules add ~0.3 s to every command's start-up)
    from scipy import stats as sps  # noqa: PLC0415

    alpha = 1.0 - level
    q1 = float(sps.t.ppf(1.0 - alpha / 2.0, n - 1))
    qm = float(sps.t.ppf(1.0 - alpha / (2.0 * family), n - 1))
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * qm / q1
    return mid - half, mid + half


def classify(p: Paired, margin: float = PRACTICAL_MARGIN_CM, family: int = 1) -> str:
    """One of ``better``, ``worse`` (hybrid vs PID, beyond the margin and significant),
    ``negligible`` (significant but |mean| < margin), ``no difference`` (CI covers 0).

    Significant: the t interval, simultaneous over ``family`` cases (`simultaneous_ci`),
    excludes 0.
    """
    lo, hi = simultaneous_ci(p, family)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "no difference"
    if lo <= 0.0 <= hi:
        return "no difference"
    if abs(p.mean_diff) < margin:
        return "negligible"
    return "better" if hi < 0 else "worse"


_WORDS = {
    "better": "the hybrid is better",
    "worse": "PID is better",
    "negligible": "a statistically detectable but negligible difference (< {m:g} {u})",
    "no difference": "no significant difference",
}

#: What each part of the conclusion rests on: scenario set -> (metrics, in words).
CONCLUSION_METRICS: dict[str, tuple[tuple[str, ...], str]] = {
    "paper": (("avg_error_cm",), "the paper's composite figure, the average position error"),
    "envelope": (
        ("gt_iae_transient_cm_s", "gt_overshoot_path_cm"),
        "the transient: IAE of the position error until settling, and the overshoot, "
        "against ground truth",
    ),
    "varied": (
        (
            "gt_avg_error_cm",
            "gt_iae_transient_cm_s",
            "gt_overshoot_path_cm",
            "gt_steady_xte_mean_cm",
        ),
        "the composite average error, the transient IAE and overshoot, and the steady-state "
        "cross-track error, against ground truth",
    ),
}


def conclusion(agg: Aggregate, margin: float = PRACTICAL_MARGIN_CM) -> list[str]:
    """Sentences stating what the paired differences hybrid − PID say, per scenario set, each
    naming the metric it rests on (`CONCLUSION_METRICS`)."""
    out = _paper_conclusion(agg, margin)
    out += _envelope_conclusion(agg)
    out += _varied_conclusion(agg)
    return out


def _paper_conclusion(agg: Aggregate, margin: float) -> list[str]:
    """The paper's paths, average error (odometry and truth).

    A difference counts when its t interval excludes 0 *and* its size is at least ``margin``
    [cm] (`PRACTICAL_MARGIN_CM`); smaller significant differences are reported as negligible.
    The intervals are simultaneous over the cases of the conclusion (Bonferroni: each at
    1 − 0.05/m for m cases), so that "better in k of m cases" is not the 5 % of chance
    rejections that m separate 95 % intervals make.
    """
    out: list[str] = []
    groups = sorted(
        {(c.key.gains, c.key.scenario, c.key.disturbance) for c in agg.cells_of("paper")}
    )
    counts: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: dict.fromkeys(_WORDS, 0))
    cases = []
    for g, s, d in groups:
        for src, what in (("odo", "odometry"), ("gt", "ground truth")):
            row = agg.pair(g, s, d, "pid", "hybrid", f"{src}_avg_error_cm")
            if row is not None and math.isfinite(row.stats.mean_diff):
                cases.append((g, s, d, src, what, row.stats))
    family = max(1, len(cases))
    for g, s, d, src, what, p in cases:
        lo, hi = simultaneous_ci(p, family)
        k = classify(p, margin, family)
        counts[(g, src)][k] += 1
        rel = p.rel_change
        rel_txt = f", {100 * rel:+.1f} %" if math.isfinite(rel) else ""
        out.append(
            f"{g} gains, {s}, {d}, vs {what}: {_WORDS[k].format(m=margin, u='cm')} (hybrid − "
            f"PID = {p.mean_diff:+.3f} cm{rel_txt}, simultaneous 95 % CI [{lo:+.3f}, {hi:+.3f}]"
            f", Wilcoxon p = {p.p_wilcoxon:.2g}, n = {p.n})."
        )
    heads: list[str] = [
        f"The paper's paths — resting on {CONCLUSION_METRICS['paper'][1]}. Intervals are "
        f"simultaneous 95 % t intervals over the {family} hybrid − PID cases below "
        f"(Bonferroni: each at {100 * (1 - 0.05 / family):.2f} %); per-metric tables show "
        "plain 95 % intervals and unadjusted p-values."
    ][: len(cases)]
    for (g, src), c in sorted(counts.items()):
        what = "odometry" if src == "odo" else "ground truth"
        n = sum(c.values())
        heads.append(
            f"{g} gains, average error vs {what}, {n} path/disturbance cases: hybrid better in "
            f"{c['better']}, PID better in {c['worse']}, negligible difference (< {margin:g} cm) "
            f"in {c['negligible']}, no significant difference in {c['no difference']}."
        )
    if heads:
        tuned = [c for (g, _), c in counts.items() if g == "tuned"]
        if tuned:
            wins = sum(c["better"] for c in tuned)
            if wins == 0:
                heads.append(
                    "With fairly tuned gains the hybrid does not beat the tuned PID in any case "
                    "tested by a margin that matters: the paper's "
                    f"{paper_improvement('circle.avg_error_cm'):.1f} % improvement in average "
                    "error is not reproduced."
                )
            else:
                heads.append(
                    f"With tuned gains the hybrid beats the tuned PID in {wins} case(s) by more "
                    f"than {margin:g} cm; see the intervals for the size of the effect."
                )
    return heads + out


def _main_gains(agg: Aggregate, cells: list[Cell]) -> str | None:
    gains = {c.key.gains for c in cells}
    return "tuned" if "tuned" in gains else (min(gains) if gains else None)


def _envelope_conclusion(agg: Aggregate) -> list[str]:
    cells = agg.cells_of("envelope")
    g = _main_gains(agg, cells)
    if g is None:
        return []
    out: list[str] = []
    scen = sorted({(c.key.scenario, c.key.disturbance) for c in cells if c.key.gains == g})
    for mk in CONCLUSION_METRICS["envelope"][0]:
        rows = [agg.pair(g, s, d, "pid", "hybrid", mk) for s, d in scen]
        ps = [r.stats for r in rows if r is not None and math.isfinite(r.stats.mean_diff)]
        if not ps:
            continue
        m = len(ps)
        lower = sum(simultaneous_ci(p, m)[1] < 0 for p in ps)
        higher = sum(simultaneous_ci(p, m)[0] > 0 for p in ps)
        lo95 = sum(p.ci_t[1] < 0 for p in ps)
        hi95 = sum(p.ci_t[0] > 0 for p in ps)
        med = float(np.median([p.mean_diff for p in ps]))
        rel = [p.rel_change for p in ps if math.isfinite(p.rel_change)]
        unit = "cm·s" if "iae" in mk else "cm"
        out.append(
            f"Envelope ({g} gains, {m} held-out cells, metric {mk}): hybrid − PID is "
            f"significantly lower in {lower} and higher in {higher} cells (simultaneous 95 % "
            f"over the {m} cells; per-cell 95 %: lower in {lo95}, higher in {hi95}); median "
            f"difference {med:+.2f} {unit}"
            + (f" ({100 * float(np.median(rel)):+.1f} % of PID's)" if rel else "")
            + "."
        )
    if out:
        out.insert(0, f"The envelope — resting on {CONCLUSION_METRICS['envelope'][1]}.")
    return out


def _varied_conclusion(agg: Aggregate) -> list[str]:
    cells = agg.cells_of("varied")
    g = _main_gains(agg, cells)
    if g is None:
        return []
    out: list[str] = []
    scen = sorted({(c.key.scenario, c.key.disturbance) for c in cells if c.key.gains == g})
    for s, d in scen:
        parts = []
        for mk in CONCLUSION_METRICS["varied"][0]:
            r = agg.pair(g, s, d, "pid", "hybrid", mk)
            if r is None or not math.isfinite(r.stats.mean_diff):
                continue
            p = r.stats
            lo, hi = p.ci_t
            sig = "significant" if (lo > 0 or hi < 0) else "not significant"
            parts.append(f"{mk} {p.mean_diff:+.3f} [{lo:+.3f}, {hi:+.3f}] ({sig}, n = {p.n})")
        if parts:
            out.append(f"Varied robots, {s} ({g} gains): hybrid − PID " + "; ".join(parts) + ".")
    if out:
        out.insert(0, f"Varied robots — resting on {CONCLUSION_METRICS['varied'][1]} (95 % t).")
    return out
