"""Paired statistics on synthetic data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzydrive.experiment.stats import paired, summarize


def test_summarize_counts_missing() -> None:
    s = summarize([1.0, 2.0, 3.0, None, math.nan])
    assert (s.mean, s.n, s.n_missing) == (2.0, 3, 2)
    assert s.std == 1.0


def test_known_difference_is_covered() -> None:
    rng = np.random.default_rng(7)
    a = rng.normal(10.0, 2.0, 30)  # seed-to-seed variation shared by both controllers
    b = a - 1.0 + rng.normal(0.0, 0.3, 30)
    p = paired(a, b)
    assert p.ci_t[0] < -1.0 < p.ci_t[1]
    assert p.ci_boot[0] < -1.0 < p.ci_boot[1]
    assert p.p_wilcoxon < 1e-4
    assert p.verdict() == "B better"


def test_no_difference_is_not_significant() -> None:
    rng = np.random.default_rng(11)
    a = rng.normal(5.0, 1.0, 30)
    b = a + rng.normal(0.0, 0.2, 30)
    p = paired(a, b)
    assert p.ci_t[0] < 0.0 < p.ci_t[1]
    assert p.p_wilcoxon > 0.05
    assert p.verdict() == "no significant difference"


def test_identical_and_degenerate() -> None:
    p = paired([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert p.mean_diff == 0.0 and p.p_wilcoxon == 1.0
    q = paired([1.0, None], [2.0, 3.0])
    assert q.n == 1 and math.isnan(q.ci_t[0])


def test_a_failed_run_is_reported_as_failed_not_unsettled() -> None:
    """The table must not call a run that never finished 'unsettled', nor average it in."""
    from pathlib import Path

    from fuzzydrive.experiment.report import aggregate, table_rows
    from fuzzydrive.experiment.runner import RunResult, RunSpec
    from fuzzydrive.experiment.scenarios import make_scenarios

    (sc,) = make_scenarios("line")
    results = []
    for c in ("pid", "hybrid"):
        for seed in (1, 2, 3):
            spec = RunSpec(sc, c, seed, "nominal", Path(f"/nonexistent/{c}{seed}.csv"))
            if c == "hybrid" and seed == 3:
                results.append(RunResult(spec, "interrupted", error="PortLost: gone"))
                continue
            m = {"odo_avg_error_cm": 2.0 + seed, "odo_settling_time_s": math.nan}
            results.append(RunResult(spec, "done", metrics=m))  # type: ignore[arg-type]
    rows = table_rows(aggregate(results, {}), "default", "nominal", "odo")
    avg = next(r for r in rows if r[1] == "Average error (cm)")
    assert avg[4] == "3.50 ± 0.71 (1 failed)"
    assert "unsettled" not in avg[4]
    settle = [r for r in rows if r[1] == "Settling time (s)"]
    assert not settle  # the line has no settling row; the circle's would say 'never'


def test_conclusion_intervals_are_simultaneous_over_its_cases() -> None:
    """16 cases at 95 % each call ~1 of them 'better' by chance: the family is corrected."""
    from fuzzydrive.experiment.report import classify
    from fuzzydrive.experiment.stats import Paired

    def pair(mean: float, ci: tuple[float, float], n: int) -> Paired:
        return Paired(mean, ci, ci, 0.01, 0.01, n, 0.95, 0.1)

    p = pair(0.5, (0.05, 0.95), 10)
    assert classify(p) == "worse"  # one case alone: its 95 % interval excludes 0
    assert classify(p, family=16) == "no difference"  # Bonferroni over 16 cases: it does not
    tight = pair(0.5, (0.45, 0.55), 30)
    assert classify(tight, family=16) == "worse"
    zero_sd = pair(0.2, (0.2, 0.2), 30)
    assert classify(zero_sd, family=16) == "worse"


def test_one_value_has_no_spread_rather_than_zero_spread() -> None:
    """A sample std of one run is undefined; '± 0.00' would claim a perfectly repeatable run."""
    from fuzzydrive.experiment.aggregate import Cell, CellKey
    from fuzzydrive.experiment.tables import _ms

    s = summarize([2.5, None])
    assert s.n == 1 and math.isnan(s.std)
    cell = Cell(CellKey("default", "line", "nominal", "pid"), 2, 0, [1, 2], {"odo_avg_error_cm": s})
    assert _ms(cell, "odo_avg_error_cm") == "2.50 (n = 1) (1 missing)"


def test_the_papers_improvements_are_computed_from_its_table() -> None:
    from fuzzydrive.experiment.aggregate import PAPER_TABLE6, paper_improvement

    assert paper_improvement("circle.avg_error_cm") == pytest.approx(43.75)  # (12.8 - 7.2) / 12.8
    assert paper_improvement("line.avg_error_cm") == pytest.approx(100 * (6.3 - 3.1) / 6.3)
    assert all(0 < paper_improvement(k) < 100 for k in PAPER_TABLE6 if "." in k)
