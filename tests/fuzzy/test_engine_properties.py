"""Property tests of the engine and the rule compiler on random systems (Hypothesis draws them)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fuzzydrive.compiler import CompileError, compile_table
from fuzzydrive.fuzzy import Engine

from .randfis import random_fis, random_inputs
from .reference import reference_eval

seeds = st.integers(0, 2**32 - 1)
mamdani_methods = st.tuples(
    st.sampled_from(["min", "prod"]),
    st.sampled_from(["max", "probor"]),
    st.sampled_from(["min", "prod"]),
    st.sampled_from(["max", "sum", "probor"]),
    st.sampled_from(["centroid", "bisector", "mom", "som", "lom"]),
)


@given(seeds, mamdani_methods)
@settings(max_examples=60)
def test_mamdani_engine_equals_the_reference(seed: int, methods: tuple[str, ...]) -> None:
    and_m, or_m, imp, agg, defuzz = methods
    rng = np.random.default_rng(seed)
    fis = random_fis(
        rng, and_method=and_m, or_method=or_m, imp_method=imp, agg_method=agg, defuzz_method=defuzz
    )
    xs = random_inputs(rng, fis, 4)
    for row, out in zip(xs, Engine(fis).batch(xs), strict=True):
        ref = reference_eval(fis, list(row))
        for o, var in enumerate(fis.outputs):
            span = var.range[1] - var.range[0]
            assert out[o] == pytest.approx(ref[o], abs=1e-9 * span), (fis, row, o)


@given(seeds, st.sampled_from(["wtaver", "wtsum"]))
@settings(max_examples=60)
def test_sugeno_engine_equals_the_reference(seed: int, defuzz: str) -> None:
    rng = np.random.default_rng(seed)
    fis = random_fis(rng, sugeno=True, defuzz_method=defuzz)
    xs = random_inputs(rng, fis, 4)
    for row, out in zip(xs, Engine(fis).batch(xs), strict=True):
        ref = reference_eval(fis, list(row))
        assert out == pytest.approx(ref, abs=1e-9 * 40)


@given(seeds, st.booleans(), st.integers(2, 12), st.sampled_from(["int16", "int8"]))
@settings(max_examples=60)
def test_compiled_nodes_are_the_engine_within_half_an_lsb(
    seed: int, sugeno: bool, n: int, fmt: str
) -> None:
    rng = np.random.default_rng(seed)
    fis = random_fis(rng, sugeno=sugeno, defuzz_method="wtaver" if sugeno else "centroid")
    assume(len(fis.inputs) <= 2)
    try:
        table = compile_table(fis, n, fmt)
    except CompileError:
        assume(False)
        return
    engine = Engine(fis, points=table.points)
    axes = [np.linspace(v.range[0], v.range[1], n) for v in fis.inputs]
    for idx in np.ndindex(*table.grid):
        want = engine([float(axes[d][i]) for d, i in enumerate(idx)])
        for k, f in enumerate(table.frac_bits):
            assert abs(table.values[(k, *idx)] / 2.0**f - want[k]) <= 0.5 / 2.0**f + 1e-9
