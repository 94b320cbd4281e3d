"""The engine against MATLAB's documented numbers and an independent implementation."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.fuzzy import FIS, Engine, MembershipFunction, Rule, Variable, evalfis, read_fis

from .randfis import KINDS, random_fis, random_inputs
from .reference import reference_eval, sk_mf

MAMDANI = list(
    itertools.product(
        ("min", "prod"), ("max", "probor"), ("min", "prod"), ("max", "sum", "probor"),
        ("centroid", "bisector", "mom", "som", "lom"),
    )
)  # fmt: skip


@pytest.mark.parametrize(
    ("x", "expected"), [((2, 1), 7.0169), ((4, 5), 14.4585), ((7, 8), 20.3414)]
)
def test_matlab_tipper(data_dir: Path, x: tuple[float, float], expected: float) -> None:
    # MATLAB's documented evalfis results for tipper.fis (default 101 points).
    fis = read_fis(data_dir / "tipper.fis")
    assert evalfis(fis, x)[0] == pytest.approx(expected, abs=5e-5)


def test_paper_table5(rules_dir: Path) -> None:
    motor = read_fis(rules_dir / "paper_motor.fis")
    eng = Engine(motor)
    assert eng([100])[0] == pytest.approx(2.7276, abs=5e-5)
    assert eng([200])[0] == pytest.approx(2.4474, abs=5e-5)
    # 350 RPM is outside [0, 300]: clipped to 300, only 'High' fires -> 'Down' alone.
    assert eng([350])[0] == pytest.approx(0.8167, abs=5e-5)
    # Without clipping (MATLAB's raw behaviour) no rule fires: the output is mid-range.
    assert Engine(motor, clip=False)([350])[0] == pytest.approx(2.5)


def test_paper_table5_247_is_the_fine_bisector(rules_dir: Path) -> None:
    # The paper prints 2.47 at 200 RPM. Neither the 101-point centroid (2.4474) nor the exact
    # centroid (2.4524) rounds to it; the bisector of the finely sampled set does.
    motor = read_fis(rules_dir / "paper_motor.fis")
    exact_centroid = Engine(motor, points=100001)([200])[0]
    assert round(exact_centroid, 2) == 2.45
    bisector = Engine(replace(motor, defuzz_method="bisector"), points=100001)([200])[0]
    assert round(bisector, 2) == 2.47
    # ... while 2.73 and 0.817 are the 101-point centroid values.
    assert round(Engine(motor)([100])[0], 2) == 2.73
    assert round(Engine(motor)([350])[0], 3) == 0.817


@pytest.mark.parametrize("kind", KINDS)
def test_membership_functions_match_skfuzzy(kind: str) -> None:
    from fuzzydrive.fuzzy import evaluate_mf

    from .randfis import random_mf

    rng = np.random.default_rng(KINDS.index(kind))  # fixed per kind (hash() is per process)
    for _ in range(50):
        mf = random_mf(rng, -3.0, 5.0, kind, "t")
        x = np.concatenate([rng.uniform(-6, 8, 300), np.array(mf.params)])
        np.testing.assert_allclose(evaluate_mf(kind, mf.params, x), sk_mf(mf, x), atol=1e-12)


@pytest.mark.parametrize(("and_m", "or_m", "imp", "agg", "defuzz"), MAMDANI)
def test_mamdani_matches_reference(and_m: str, or_m: str, imp: str, agg: str, defuzz: str) -> None:
    rng = np.random.default_rng(MAMDANI.index((and_m, or_m, imp, agg, defuzz)))
    for _ in range(3):
        fis = random_fis(
            rng, and_method=and_m, or_method=or_m, imp_method=imp, agg_method=agg,
            defuzz_method=defuzz,
        )  # fmt: skip
        xs = random_inputs(rng, fis, 12)
        got = Engine(fis).batch(xs)
        for row, out in zip(xs, got, strict=True):
            ref = reference_eval(fis, list(row))
            for o, var in enumerate(fis.outputs):
                span = var.range[1] - var.range[0]
                assert abs(out[o] - ref[o]) <= 1e-9 * span, (fis, row, o)


@pytest.mark.parametrize(("and_m", "or_m", "defuzz"), list(
    itertools.product(("min", "prod"), ("max", "probor"), ("wtaver", "wtsum"))))  # fmt: skip
def test_sugeno_matches_reference(and_m: str, or_m: str, defuzz: str) -> None:
    rng = np.random.default_rng(len(and_m) * 7 + len(or_m) * 3 + len(defuzz))
    for _ in range(6):
        fis = random_fis(rng, sugeno=True, and_method=and_m, or_method=or_m, defuzz_method=defuzz)
        xs = random_inputs(rng, fis, 15)
        got = Engine(fis).batch(xs)
        for row, out in zip(xs, got, strict=True):
            ref = reference_eval(fis, list(row))
            for o, var in enumerate(fis.outputs):
                span = var.range[1] - var.range[0]
                assert abs(out[o] - ref[o]) <= 1e-9 * span


def test_custom_points_match_reference() -> None:
    rng = np.random.default_rng(5)
    fis = random_fis(rng, defuzz_method="centroid")
    xs = random_inputs(rng, fis, 5)
    for pts in (11, 257):
        got = Engine(fis, points=pts).batch(xs)
        for row, out in zip(xs, got, strict=True):
            assert out == pytest.approx(reference_eval(fis, list(row), pts), abs=1e-9)


def _one_input(defuzz: str = "centroid", **kw: object) -> FIS:
    inp = Variable("x", (0.0, 10.0), (
        MembershipFunction("low", "trimf", (0, 0, 5)),
        MembershipFunction("high", "trimf", (5, 10, 10)),
    ))  # fmt: skip
    out = Variable("y", (0.0, 4.0), (
        MembershipFunction("a", "trimf", (0, 1, 2)),
        MembershipFunction("b", "trimf", (2, 3, 4)),
    ))  # fmt: skip
    rules = kw.pop("rules", (Rule((1,), (1,)), Rule((2,), (2,))))
    return FIS("t", "mamdani", (inp,), (out,), rules, defuzz_method=defuzz)  # type: ignore[arg-type]


def test_no_rule_fires_gives_mid_range() -> None:
    # Only 'low' has a rule; at x = 7 it does not fire: MATLAB returns mean(range) = 2.
    fis = _one_input(rules=(Rule((1,), (1,)),))
    for method in ("centroid", "bisector", "mom", "som", "lom"):
        assert Engine(replace(fis, defuzz_method=method))([7.0])[0] == 2.0


def test_not_weight_and_dont_care() -> None:
    fis = _one_input()
    # NOT low at x = 2.5 has membership 1 - 0.5 = 0.5; the rule fires with weight 0.4 -> 0.2.
    negated = replace(fis, rules=(Rule((-1,), (2,), 0.4),))
    w = Engine(negated).firing_strengths(np.array([[2.5]]))
    assert w[0, 0] == pytest.approx(0.2)
    # A don't-care consequent means the rule says nothing about that output.
    two = replace(
        fis,
        outputs=(fis.outputs[0], replace(fis.outputs[0], name="z")),
        rules=(Rule((1,), (1, 0)), Rule((2,), (2, 2))),
    )
    y, z = Engine(two)([0.0])
    assert y == pytest.approx(1.0)  # only 'a' fires for y
    assert z == pytest.approx(2.0)  # nothing fires for z: mid-range


def test_dont_care_input_is_connective_identity() -> None:
    a = Variable("a", (0.0, 1.0), (MembershipFunction("t", "trimf", (0, 1, 1)),))
    b = Variable("b", (0.0, 1.0), (MembershipFunction("t", "trimf", (0, 1, 1)),))
    out = Variable("y", (0.0, 1.0), (MembershipFunction("c", "constant", (1.0,)),))
    fis_and = FIS(
        "s", "sugeno", (a, b), (out,), (Rule((1, 0), (1,), 1.0, 1),), defuzz_method="wtaver"
    )
    fis_or = replace(fis_and, rules=(Rule((1, 0), (1,), 1.0, 2),))
    x = np.array([[0.3, 0.9]])
    assert Engine(fis_and).firing_strengths(x)[0, 0] == pytest.approx(0.3)
    assert Engine(fis_or).firing_strengths(x)[0, 0] == pytest.approx(0.3)


def test_batch_equals_single_and_rejects_bad_shapes(rules_dir: Path) -> None:
    fis = read_fis(rules_dir / "paper_gains.fis")
    eng = Engine(fis)
    xs = np.random.default_rng(1).uniform(-1.2, 1.2, (40, 2))
    batch = eng.batch(xs)
    for row, out in zip(xs, batch, strict=True):
        np.testing.assert_array_equal(eng(row), out)
    with pytest.raises(ValueError, match="shape"):
        eng.batch(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        eng([np.nan, 0.0])
    with pytest.raises(ValueError, match="points"):
        Engine(fis, points=1)


def test_paper_gains_zero_error_is_medium(rules_dir: Path) -> None:
    # e = de = 0: only Z x Z fires -> M for all three gains (centroid of each M set).
    fis = read_fis(rules_dir / "paper_gains.fis")
    out = Engine(fis)([0.0, 0.0])
    for o, var in enumerate(fis.outputs):
        m = var.mfs[2]
        assert m.name == "M"
        grid = np.linspace(*var.range, 101)
        from fuzzydrive.fuzzy import evaluate_mf

        mu = evaluate_mf("trimf", m.params, grid)
        assert out[o] == pytest.approx(float(mu @ grid / mu.sum()))


def test_linear_saturation_mfs_match_matlab() -> None:
    # MATLAB R2022a's linsmf / linzmf: a linear ramp between foot and shoulder, a crisp step
    # at a when a == b (1 from a on for linsmf, 0 from a on for linzmf).
    from fuzzydrive.fuzzy import evaluate_mf

    x = np.array([0.0, 4.0, 4.5, 5.0, 6.0, 7.0])
    np.testing.assert_allclose(evaluate_mf("linsmf", (4, 6), x), [0, 0, 0.25, 0.5, 1, 1])
    np.testing.assert_allclose(evaluate_mf("linzmf", (4, 6), x), [1, 1, 0.75, 0.5, 0, 0])
    np.testing.assert_array_equal(evaluate_mf("linsmf", (5, 5), x), [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(evaluate_mf("linzmf", (5, 5), x), [1, 1, 1, 0, 0, 0])
    text = (
        "[System]\nName='l'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\nNumRules=2\n"
        "[Input1]\nName='x'\nRange=[0 10]\nNumMFs=2\n"
        "MF1='up':'linsmf',[4 6]\nMF2='down':'linzmf',[4 6]\n"
        "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=2\n"
        "MF1='hi':'linsmf',[0.5 1]\nMF2='lo':'linzmf',[0 0.5]\n"
        "[Rules]\n1, 1 (1) : 1\n2, 2 (1) : 1\n"
    )
    from fuzzydrive.fuzzy import format_fis, parse_fis

    fis = parse_fis(text)
    assert parse_fis(format_fis(fis)) == fis
    assert evalfis(fis, [9.0])[0] > 0.5 > evalfis(fis, [1.0])[0]
    with pytest.raises(ValueError, match="non-decreasing"):
        parse_fis(text.replace("'linsmf',[4 6]", "'linsmf',[6 4]"))


def test_sugeno_weighted_average_divides_by_every_rule() -> None:
    # MATLAB divides each output's sum of w * z by the total firing strength of all rules
    # (sumAntecedentOutputs), including rules whose consequent for that output is 0; only
    # when no rule fires at all is an output its mid-range.
    x = Variable("x", (0.0, 10.0), (
        MembershipFunction("low", "trimf", (0, 0, 10)),
        MembershipFunction("high", "trimf", (0, 10, 10)),
    ))  # fmt: skip
    y = Variable("y", (0.0, 10.0), (MembershipFunction("c", "constant", (4.0,)),))
    z = Variable("z", (0.0, 10.0), (MembershipFunction("c", "constant", (8.0,)),))
    rules = (Rule((1,), (1, 0)), Rule((2,), (0, 1)))
    fis = FIS("s", "sugeno", (x,), (y, z), rules, defuzz_method="wtaver")
    # x = 2.5: low 0.75, high 0.25 -> y = 0.75 * 4 / 1, z = 0.25 * 8 / 1.
    np.testing.assert_allclose(Engine(fis)([2.5]), [3.0, 2.0])
    # x = 10: only 'high' fires -> y = 0 / 1 = 0, not mid-range.
    np.testing.assert_allclose(Engine(fis)([10.0]), [0.0, 8.0])
    np.testing.assert_allclose(Engine(replace(fis, defuzz_method="wtsum"))([2.5]), [3.0, 2.0])
    # Nothing fires at all: every output is mid-range.
    only_low = replace(fis, rules=(Rule((1,), (1, 1)),))
    np.testing.assert_allclose(Engine(only_low)([10.0]), [5.0, 5.0])


def test_rule_with_every_antecedent_dont_care_is_matlabs() -> None:
    # MATLAB starts an AND rule at 1 and an OR rule at 0 and skips don't-care terms, so a
    # rule with no antecedent at all fires fully (times its weight) under AND, never under OR.
    from fuzzydrive.fuzzy import parse_fis

    text = (
        "[System]\nName='d'\nType='sugeno'\nNumInputs=1\nNumOutputs=1\nNumRules=2\n"
        "[Input1]\nName='x'\nRange=[0 10]\nNumMFs=1\nMF1='high':'trimf',[0 10 10]\n"
        "[Output1]\nName='y'\nRange=[0 10]\nNumMFs=2\n"
        "MF1='one':'constant',[1]\nMF2='nine':'constant',[9]\n"
        "[Rules]\n1, 2 (1) : 1\n0, 1 (0.5) : {conn}\n"
    )
    fis = parse_fis(text.format(conn=1))
    np.testing.assert_allclose(Engine(fis).firing_strengths(np.array([[5.0]])), [[0.5, 0.5]])
    assert Engine(fis)([5.0])[0] == pytest.approx((0.5 * 9 + 0.5 * 1) / 1.0)
    fis_or = parse_fis(text.format(conn=2))
    np.testing.assert_allclose(Engine(fis_or).firing_strengths(np.array([[5.0]])), [[0.5, 0]])


def test_trapmf_with_crossed_shoulders_is_a_low_triangle() -> None:
    # MATLAB's trapmf only requires a <= b and c <= d: with c < b it is a triangle whose peak
    # is below 1 (min of the two ramps).
    from fuzzydrive.fuzzy import evaluate_mf, parse_fis

    x = np.array([0.0, 3.0, 5.0, 7.0, 10.0])
    np.testing.assert_allclose(evaluate_mf("trapmf", (0, 6, 4, 10), x), [0, 0.5, 5 / 6, 0.5, 0])
    text = (
        "[System]\nName='t'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\nNumRules=1\n"
        "[Input1]\nName='x'\nRange=[0 10]\nNumMFs=1\nMF1='m':'trapmf',[{p}]\n"
        "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='b':'trimf',[0 1 1]\n"
        "[Rules]\n1, 1 (1) : 1\n"
    )
    assert parse_fis(text.format(p="0 6 4 10")).inputs[0].mfs[0].params == (0, 6, 4, 10)
    for bad in ("6 0 8 10", "0 2 8 6"):
        with pytest.raises(ValueError, match="trapmf parameters"):
            parse_fis(text.format(p=bad))


def test_saturating_mfs_evaluate_without_numpy_warnings() -> None:
    # exp() overflowing in a steep sigmf, or a gbellmf with b < 0 at its centre, have exact
    # limits (0) that MATLAB returns too; they must not print RuntimeWarnings in `fis eval`.
    import warnings

    from fuzzydrive.fuzzy import evaluate_mf

    x = np.array([0.0, 50.0, 100.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(evaluate_mf("sigmf", (50, 50), x), [0, 0.5, 1])
        np.testing.assert_allclose(evaluate_mf("gbellmf", (10, -1, 50), x), [25 / 26, 0, 25 / 26])
        np.testing.assert_allclose(evaluate_mf("dsigmf", (-50, 20, 50, 80), x), [1, 0, 1])
