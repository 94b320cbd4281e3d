"""The firmware's exact integer table interpolation, modelled bit for bit in Python.

The C++ gain scheduler (firmware/core) implements the same arithmetic; tests check the two
agree on every grid node and between nodes. The algorithm (docs/rule-compiler.md):

* a lookup position ``u`` is Q15: 0 is the input's minimum, 32768 its maximum; values
  outside [0, 32768] are clipped;
* along an axis of N nodes: ``p = u * (N - 1)``, ``cell = p >> 15``, ``f = p & 0x7FFF``; at
  the top end (``cell >= N - 1``) ``cell = N - 2`` and ``f = 32768``;
* linear blend with round-half-up: ``(a * (32768 - f) + b * f + 16384) >> 15`` (arithmetic
  shift, i.e. floor), first along input 0 on both neighbouring rows of input 1, then along
  input 1. Every intermediate fits an int32.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

POS_FRAC_BITS = 15
POS_ONE = 1 << POS_FRAC_BITS
_HALF = 1 << (POS_FRAC_BITS - 1)

IntArray = npt.NDArray[np.int64]


def _axis(u: IntArray, n: int) -> tuple[IntArray, IntArray]:
    u = np.clip(u, 0, POS_ONE)
    p = u * (n - 1)
    cell = p >> POS_FRAC_BITS
    frac = p & (POS_ONE - 1)
    top = cell >= n - 1
    cell = np.where(top, n - 2, cell)
    frac = np.where(top, POS_ONE, frac)
    return cell, frac


def _blend(a: IntArray, b: IntArray, f: IntArray) -> IntArray:
    out: IntArray = (a * (POS_ONE - f) + b * f + _HALF) >> POS_FRAC_BITS
    return out


def lookup_batch(
    table: npt.ArrayLike, u0: npt.ArrayLike, u1: npt.ArrayLike | None = None
) -> IntArray:
    """Interpolate stored values at Q15 positions, exactly as the firmware does.

    Parameters
    ----------
    table : int array, shape (outputs, N0, N1) or (outputs, N0) for a 1-input table
        The stored (quantised) table values.
    u0, u1 : int arrays of the same shape
        Q15 positions along input 0 and input 1 (u1 is ignored / may be None for 1-D).

    Returns
    -------
    int64 array, shape (outputs, *u0.shape)
        Interpolated values in the table's stored units.
    """
    t = np.asarray(table, dtype=np.int64)
    a0 = np.asarray(u0, dtype=np.int64)
    if t.ndim == 2:
        n0 = t.shape[1]
        if n0 < 2:
            raise ValueError("a table axis needs at least 2 nodes")
        i0, f0 = _axis(a0, n0)
        return _blend(t[:, i0], t[:, i0 + 1], f0)
    if t.ndim != 3:
        raise ValueError(f"table must have shape (outputs, N0[, N1]), got {t.shape}")
    if u1 is None:
        raise ValueError("a 2-input table needs u1")
    a1 = np.asarray(u1, dtype=np.int64)
    n0, n1 = t.shape[1], t.shape[2]
    if n0 < 2 or n1 < 2:
        raise ValueError("a table axis needs at least 2 nodes")
    i0, f0 = _axis(a0, n0)
    i1, f1 = _axis(a1, n1)
    v0 = _blend(t[:, i0, i1], t[:, i0 + 1, i1], f0)
    v1 = _blend(t[:, i0, i1 + 1], t[:, i0 + 1, i1 + 1], f0)
    return _blend(v0, v1, f1)


def lookup(table: npt.ArrayLike, u0: int, u1: int = 0) -> list[int]:
    """One lookup: the interpolated stored value of every output at positions (u0, u1)."""
    res = lookup_batch(table, np.array([u0]), np.array([u1]))
    return [int(v) for v in res[:, 0]]


def position(x: npt.ArrayLike, lo: float, hi: float) -> IntArray:
    """Q15 lookup position of physical input values `x` on the range [lo, hi] (rounded, clipped)."""
    xs = np.asarray(x, dtype=np.float64)
    u = np.floor((xs - lo) / (hi - lo) * POS_ONE + 0.5).astype(np.int64)
    out: IntArray = np.clip(u, 0, POS_ONE)
    return out
