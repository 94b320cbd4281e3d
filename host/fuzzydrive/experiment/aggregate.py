"""Experiment runs aggregated: per-cell summaries over seeds, paired comparisons, the
conclusion, and the paper's Table 6 for reference.

The conclusion is generated from the numbers: for each path, disturbance and gain set, the
paired difference hybrid − PID of the average error (odometry and truth) with its 95 % t
interval decides between "hybrid better", "PID better" and "no significant difference".
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np

from fuzzydrive.experiment.metrics import METRIC_NAMES
from fuzzydrive.experiment.runner import RunResult
from fuzzydrive.experiment.stats import paired, summarize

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
CTRL_LABEL = {
    "pid": "PID",
    "flc": "FLC",
    "hybrid": "Hybrid",
    "kanayama": "Kanayama",
    "alg2": "Alg. 2",
}
#: Metrics that get paired comparisons (odo_/gt_ prefixed).
PAIRED_METRICS = (
    "avg_error_cm",
    "max_error_cm",
    "rms_error_cm",
    "settling_time_s",
    "steady_state_error_cm",
    "angular_dev_deg",
    "path_dist_avg_cm",
)
PAIRS = (("pid", "hybrid"), ("flc", "hybrid"), ("pid", "flc"))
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


def aggregate(results: list[RunResult], config: dict[str, Any]) -> dict[str, Any]:
    """Every figure of an experiment as one JSON-able dict.

    Returns
    -------
    dict
        ``config``; ``cells`` (per gains/scenario/disturbance/controller: runs, failures,
        mean/std/n of every metric); ``paired`` (B − A per pair of controllers, metric, with
        t and bootstrap CIs and the Wilcoxon p); ``tuned_vs_default``; ``exec_time``;
        ``paper_table6``; ``conclusion`` (sentences).
    """
    by_cell: dict[tuple[str, str, str, str], list[RunResult]] = defaultdict(list)
    for r in results:
        by_cell[r.spec.key()].append(r)
    metric_keys = (
        [f"odo_{m}" for m in METRIC_NAMES]
        + [f"gt_{m}" for m in METRIC_NAMES]
        + ["overshoot_cm", "omega_rate_rms", "exec_us_mean", "exec_us_max", "duration_s"]
    )
    cells = []
    for key in sorted(by_cell):
        rs = sorted(by_cell[key], key=lambda r: r.spec.seed)
        ms = {}
        for mk in metric_keys:
            # over the runs that finished: a failed run is counted in "failed", not as a
            # missing value (which the table calls "unsettled")
            got = [r.metrics.get(mk) for r in rs if r.ok]
            if all(v is None for v in got):
                continue
            ms[mk] = summarize(got).as_dict()
        cells.append(
            {
                "gains": key[0],
                "scenario": key[1],
                "disturbance": key[2],
                "controller": key[3],
                "runs": len(rs),
                "failed": sum(not r.ok for r in rs),
                "seeds": [r.spec.seed for r in rs],
                "metrics": ms,
            }
        )

    def series(g: str, s: str, d: str, c: str, mk: str) -> dict[int, float]:
        return {
            r.spec.seed: _f(r.metrics.get(mk)) if r.ok else math.nan
            for r in by_cell.get((g, s, d, c), [])
        }

    groups = sorted({k[:3] for k in by_cell})
    controllers = sorted({k[3] for k in by_cell})
    pair_rows = []
    for g, s, d in groups:
        for a, b in PAIRS:
            if a not in controllers or b not in controllers:
                continue
            for base in PAIRED_METRICS:
                for src in ("odo", "gt"):
                    mk = f"{src}_{base}"
                    sa, sb = series(g, s, d, a, mk), series(g, s, d, b, mk)
                    seeds = sorted(set(sa) & set(sb))
                    if not seeds or all(math.isnan(sa[k]) for k in seeds):
                        continue
                    p = paired([sa[k] for k in seeds], [sb[k] for k in seeds])
                    row = {"gains": g, "scenario": s, "disturbance": d, "a": a, "b": b}
                    row.update({"metric": mk, **p.as_dict(), "verdict": p.verdict()})
                    pair_rows.append(row)
    tvd = []
    gain_sets = sorted({k[0] for k in by_cell})
    if "default" in gain_sets and "tuned" in gain_sets:
        for _, s, d in [x for x in groups if x[0] == "tuned"]:
            for c in controllers:
                for mk in ("odo_avg_error_cm", "gt_avg_error_cm"):
                    sa, sb = series("default", s, d, c, mk), series("tuned", s, d, c, mk)
                    seeds = sorted(set(sa) & set(sb))
                    if not seeds:
                        continue
                    p = paired([sa[k] for k in seeds], [sb[k] for k in seeds])
                    tvd.append(
                        {"scenario": s, "disturbance": d, "controller": c, "metric": mk}
                        | p.as_dict()
                    )
    exec_rows: dict[str, dict[str, Any]] = {}
    for c in controllers:
        mine = [r for r in results if r.spec.controller == c and r.ok]
        vals = [_f(r.metrics.get("exec_us_mean")) for r in mine]
        worst = [_f(r.metrics.get("exec_us_max")) for r in mine]
        finite = [v for v in vals if math.isfinite(v)]
        exec_rows[c] = (
            {
                "exec_us_mean": float(np.mean(finite)),
                "exec_us_worst": float(max(w for w in worst if math.isfinite(w))),
                "n": len(finite),
            }
            if finite
            else {"exec_us_mean": None, "note": NA_EXEC}
        )
    out = {
        "config": config,
        "cells": cells,
        "paired": pair_rows,
        "tuned_vs_default": tvd,
        "exec_time": exec_rows,
        "paper_table6": {
            k: {kk: (list(vv) if isinstance(vv, tuple) else vv) for kk, vv in v.items()}
            for k, v in PAPER_TABLE6.items()
        },
        "failed_runs": sum(not r.ok for r in results),
        "runs": len(results),
    }
    out["conclusion"] = conclusion(out)
    return out


def find_cell(agg: dict[str, Any], g: str, s: str, d: str, c: str) -> dict[str, Any] | None:
    """The aggregate's cell of (gains, scenario, disturbance, controller), or None."""
    for cell in agg["cells"]:
        if (cell["gains"], cell["scenario"], cell["disturbance"], cell["controller"]) == (
            g,
            s,
            d,
            c,
        ):
            return dict(cell)
    return None


def find_pair(  # noqa: PLR0917
    agg: dict[str, Any], g: str, s: str, d: str, a: str, b: str, mk: str
) -> dict[str, Any] | None:
    """The paired comparison b - a of metric ``mk`` in (gains, scenario, disturbance), or None."""
    for p in agg["paired"]:
        if (p["gains"], p["scenario"], p["disturbance"], p["a"], p["b"], p["metric"]) == (
            g,
            s,
            d,
            a,
            b,
            mk,
        ):
            return dict(p)
    return None


def paper_improvement(key: str) -> float:
    """The paper's hybrid-over-PID improvement of a Table 6 row [%], computed from its values
    (``circle.avg_error_cm``: (12.8 - 7.2) / 12.8 = 43.75 %)."""
    row = PAPER_TABLE6[key]
    pid, hybrid = float(row["pid"]), float(row["hybrid"])
    return 100.0 * (pid - hybrid) / pid


PRACTICAL_MARGIN_CM = 0.1


def simultaneous_ci(p: dict[str, Any], family: int, level: float = 0.95) -> tuple[float, float]:
    """The pair's t interval widened to a Bonferroni-simultaneous one over ``family`` cases.

    ``p["ci_t"]`` is a ``level`` Student-t interval of ``n`` differences; the returned one has
    level ``1 - (1 - level) / family`` (the same interval when ``family`` is 1).
    """
    lo, hi = p["ci_t"]
    n = int(p.get("n") or 0)
    if family <= 1 or n < 2 or not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    # scipy here only when used (its submodules add ~0.3 s to every command's start-up)
    from scipy import stats as sps  # noqa: PLC0415

    alpha = 1.0 - level
    q1 = float(sps.t.ppf(1.0 - alpha / 2.0, n - 1))
    qm = float(sps.t.ppf(1.0 - alpha / (2.0 * family), n - 1))
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * qm / q1
    return mid - half, mid + half


def classify(p: dict[str, Any], margin: float = PRACTICAL_MARGIN_CM, family: int = 1) -> str:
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
    if abs(p["mean_diff"]) < margin:
        return "negligible"
    return "better" if hi < 0 else "worse"


_WORDS = {
    "better": "the hybrid is better",
    "worse": "PID is better",
    "negligible": "a statistically detectable but negligible difference (< {m:g} cm)",
    "no difference": "no significant difference",
}


def conclusion(agg: dict[str, Any], margin: float = PRACTICAL_MARGIN_CM) -> list[str]:
    """Sentences stating what the paired differences say (hybrid vs PID, average error).

    A difference counts when its t interval excludes 0 *and* its size is at least ``margin``
    [cm] (`PRACTICAL_MARGIN_CM`); smaller significant differences are reported as negligible.
    The intervals are simultaneous over the cases of the conclusion (Bonferroni: each at
    1 − 0.05/m for m cases), so that "better in k of m cases" is not the 5 % of chance
    rejections that m separate 95 % intervals make.
    """
    out: list[str] = []
    groups = sorted({(c["gains"], c["scenario"], c["disturbance"]) for c in agg["cells"]})
    counts: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: dict.fromkeys(_WORDS, 0))
    cases = []
    for g, s, d in groups:
        for src, what in (("odo", "odometry"), ("gt", "ground truth")):
            p = find_pair(agg, g, s, d, "pid", "hybrid", f"{src}_avg_error_cm")
            if p is not None and math.isfinite(p["mean_diff"]):
                cases.append((g, s, d, src, what, p))
    family = max(1, len(cases))
    for g, s, d, src, what, p in cases:
        lo, hi = simultaneous_ci(p, family)
        k = classify(p, margin, family)
        counts[(g, src)][k] += 1
        rel = p.get("rel_change")
        rel_txt = f", {100 * rel:+.1f} %" if isinstance(rel, float) and math.isfinite(rel) else ""
        out.append(
            f"{g} gains, {s}, {d}, vs {what}: {_WORDS[k].format(m=margin)} (hybrid − PID = "
            f"{p['mean_diff']:+.3f} cm{rel_txt}, simultaneous 95 % CI [{lo:+.3f}, {hi:+.3f}]"
            f", Wilcoxon p = {p['p_wilcoxon']:.2g}, n = {p['n']})."
        )
    heads: list[str] = [
        f"Intervals are simultaneous 95 % t intervals over the {family} hybrid − PID cases "
        f"below (Bonferroni: each at {100 * (1 - 0.05 / family):.2f} %); per-metric tables show "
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


# ---- figures ----
