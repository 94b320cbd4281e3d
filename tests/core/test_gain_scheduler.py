"""The C++ table lookups are bit-identical to the compiler's Python model (whole grid and between
nodes), and the compiled-in tables are the compiler's output."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.compiler import fixedpoint
from fuzzydrive.compiler.table import compile_table
from fuzzydrive.fuzzy.fisfile import read_fis

ROOT = Path(__file__).resolve().parents[2]


def _gain_table(lib: ctypes.CDLL) -> np.ndarray:
    n_out, n0, n1 = lib.fd_sched_num_outputs(), lib.fd_sched_grid(0), lib.fd_sched_grid(1)
    return np.array(
        [
            [[lib.fd_sched_entry(k, i, j) for j in range(n1)] for i in range(n0)]
            for k in range(n_out)
        ],
        dtype=np.int64,
    )


def _motor_table(lib: ctypes.CDLL) -> np.ndarray:
    return np.array([[lib.fd_motor_entry(i) for i in range(lib.fd_motor_grid())]], dtype=np.int64)


def _positions(n: int, rng: np.random.Generator) -> np.ndarray:
    nodes = (np.arange(n) * 32768) // (n - 1)
    edges = np.array([-5, -1, 0, 1, 2, 16383, 16384, 32767, 32768, 32769, 40000, -(2**20)])
    near = np.concatenate([nodes - 1, nodes + 1])
    return np.concatenate([nodes, edges, near, rng.integers(0, 32769, 2000)])


def _lookup_many(lib: ctypes.CDLL, k: int, u0: np.ndarray, u1: np.ndarray) -> np.ndarray:
    n = len(u0)
    a0 = (ctypes.c_int32 * n)(*u0.tolist())
    a1 = (ctypes.c_int32 * n)(*u1.tolist())
    out = (ctypes.c_int32 * n)()
    lib.fd_sched_lookup_many(k, a0, a1, out, n)
    return np.array(out[:], dtype=np.int64)


def test_bilinear_bit_exact(lib: ctypes.CDLL) -> None:
    table = _gain_table(lib)
    rng = np.random.default_rng(7)
    p0 = _positions(table.shape[1], rng)
    p1 = _positions(table.shape[2], rng)
    g0, g1 = np.meshgrid(p0[:200], p1[:200], indexing="ij")
    u0 = np.concatenate([g0.ravel(), rng.integers(-100, 32869, 20000)])
    u1 = np.concatenate([g1.ravel(), rng.integers(-100, 32869, 20000)])
    expected = fixedpoint.lookup_batch(table, u0, u1)
    for k in range(table.shape[0]):
        assert np.array_equal(_lookup_many(lib, k, u0, u1), expected[k]), k
    # and the scalar model API
    for a, b in [(0, 0), (32768, 32768), (12345, 30000), (1, 32767)]:
        assert fixedpoint.lookup(table, a, b) == [lib.fd_sched_lookup(k, a, b) for k in range(3)]


def test_nodes_return_table_values(lib: ctypes.CDLL) -> None:
    table = _gain_table(lib)
    n0, n1 = table.shape[1:]
    for i in range(n0):
        for j in range(n1):
            u0, u1 = (i * 32768) // (n0 - 1), (j * 32768) // (n1 - 1)
            if (i * 32768) % (n0 - 1) or (j * 32768) % (n1 - 1):
                continue  # node not exactly representable in Q15
            assert [lib.fd_sched_lookup(k, u0, u1) for k in range(3)] == list(table[:, i, j])


def test_linear_bit_exact(lib: ctypes.CDLL) -> None:
    table = _motor_table(lib)
    rng = np.random.default_rng(8)
    u = _positions(table.shape[1], rng)
    expected = fixedpoint.lookup_batch(table, u)
    got = np.array([lib.fd_motor_lookup(int(v)) for v in u])
    assert np.array_equal(got, expected[0])


def test_compiled_in_tables_are_the_compilers(lib: ctypes.CDLL) -> None:
    header = (ROOT / "firmware/generated/gain_table.h").read_text()
    if "GENERATED" not in header.splitlines()[0]:
        pytest.skip("gain_table.h is the hand-made stand-in, not compiler output")
    gains = compile_table(read_fis(ROOT / "rules/paper_gains.fis"), grid=(17, 17), fmt="int8")
    assert np.array_equal(_gain_table(lib), gains.values)
    assert lib.fd_sched_table_hash() == gains.table_hash32
    assert [lib.fd_sched_out_frac_bits(k) for k in range(3)] == list(gains.frac_bits)
    motor = compile_table(read_fis(ROOT / "rules/paper_motor.fis"), grid=(lib.fd_motor_grid(),))
    assert np.array_equal(_motor_table(lib), motor.values)


def test_eval_maps_signed_inputs(lib: ctypes.CDLL) -> None:
    # e = de = 0 sits on the centre node; the factors are Q13 versions of the stored values.
    out = (ctypes.c_int16 * 3)()
    lib.fd_sched_eval(0, 0, out)
    u = (0 + 32769) >> 1
    for k in range(3):
        raw = lib.fd_sched_lookup(k, u, u)
        fb = lib.fd_sched_out_frac_bits(k)
        expect = (raw + (1 << (fb - 14))) >> (fb - 13) if fb > 13 else raw << (13 - fb)
        assert out[k] == expect
    # saturation: beyond +-1 equals +-1
    lo, hi = (ctypes.c_int16 * 3)(), (ctypes.c_int16 * 3)()
    lib.fd_sched_eval(-(2**20), 2**20, lo)
    lib.fd_sched_eval(-32768, 32768, hi)
    assert list(lo) == list(hi)


def test_motor_flc_reproduces_paper_table5(lib: ctypes.CDLL) -> None:
    # docs/rule-bases.md: 100 RPM -> 2.7276 V, 200 -> 2.4474 V, 350 (clipped to 300) -> 0.8167 V;
    # the 17-node table interpolates these within a few 10 mV.
    for rpm, volts in [(100, 2.7276), (200, 2.4474), (350, 0.8167)]:
        assert abs(lib.fd_motor_volts_q12(rpm * 16) / 4096 - volts) < 0.06
    assert lib.fd_motor_pos_q15(0) == 0
    assert lib.fd_motor_pos_q15(300 * 16) == 32768
    assert lib.fd_motor_pos_q15(150 * 16) == 16384
