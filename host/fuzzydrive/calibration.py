"""Odometry calibration: the straight-line scale and Borenstein & Feng's UMBmark, by a model fit.

Odometry turns encoder counts into travel with the firmware's geometry: wheel diameter D times
the per-wheel corrections ``wheel_corr_left`` / ``wheel_corr_right``, and the wheelbase b times
``wheelbase_corr``. On a real robot each differs a little from the truth. Let

* ``e_l``, ``e_r``: true travel of each wheel per unit of travel the odometry believes,
* ``e_b``: true wheelbase per believed wheelbase.

Then the corrections that make the odometry true are ``wheel_corr_* x e_*`` and
``wheelbase_corr x e_b``.

*Straight* (`fit_straight`): drive a line the odometry measures as L while the true distance is
d; the mean scale ``(e_l + e_r) / 2 = d / L``.

*UMBmark* (`fit_umbmark`): drive a square n times clockwise and n times counter-clockwise with
turns in place; each run's odometry believes it is back at its start, the true end is off by a
few centimetres. The return errors depend on ``e_r / e_l`` and ``e_b`` (a square scaled as a
whole still closes, so the mean scale is not observable here: it comes from the straight run,
or stays as it is). Borenstein & Feng's closed-form correction is the first step of a
linearisation; at the error sizes of a real robot it can move the wheelbase the wrong way, so
this module fits the model instead: for given (e_l, e_r, e_b) each run's believed motion (the
odometry poses it logged, tick by tick) is replayed as the true motion it implies, and the
predicted true end poses are matched to the measured ones by least squares (scipy).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

__all__ = [
    "Corrections",
    "SquareRun",
    "believed_wheel_travel",
    "fit_straight",
    "fit_umbmark",
    "replay",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SquareRun:
    """One UMBmark run.

    Attributes
    ----------
    odo : array (n, 3)
        The odometry's poses (x [m], y [m], theta [rad]) tick by tick, from the start of the run
        to its end (as logged: ``x_mm``, ``y_mm``, ``theta_mrad``).
    true_start, true_end : (x [m], y [m], theta [rad])
        The true poses at the start and the end (measured on the floor, or the simulator's
        ground truth), in one fixed frame.
    """

    odo: FloatArray
    true_start: tuple[float, float, float]
    true_end: tuple[float, float, float]


@dataclass(frozen=True)
class Corrections:
    """The fitted error factors, and the return errors before and after (predicted by the
    model for the corrected robot: the residual of the fit) [m]."""

    e_left: float
    e_right: float
    e_wheelbase: float
    return_errors_before: tuple[float, ...]
    return_errors_after: tuple[float, ...]

    def apply(
        self, corr_left: float, corr_right: float, corr_wheelbase: float
    ) -> tuple[float, float, float]:
        """New (wheel_corr_left, wheel_corr_right, wheelbase_corr) from the current ones."""
        return corr_left * self.e_left, corr_right * self.e_right, corr_wheelbase * self.e_wheelbase


def _wrap(a: FloatArray) -> FloatArray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def believed_wheel_travel(odo: FloatArray, wheelbase_m: float) -> tuple[FloatArray, FloatArray]:
    """Per-tick travel of the left and right wheel [m] that the odometry's poses imply.

    ``wheelbase_m`` is the wheelbase the odometry uses (``wheelbase x wheelbase_corr``).
    """
    d = np.diff(odo, axis=0)
    dth = _wrap(d[:, 2])
    mid = odo[:-1, 2] + dth / 2  # the odometry integrates at the mid-heading
    ds = d[:, 0] * np.cos(mid) + d[:, 1] * np.sin(mid)
    return ds - dth * wheelbase_m / 2, ds + dth * wheelbase_m / 2


def replay(
    run: SquareRun, wheelbase_m: float, e_l: float, e_r: float, e_b: float
) -> tuple[float, float]:
    """The true end position (x, y) [m] the run's believed motion implies for these factors."""
    sl, sr = believed_wheel_travel(run.odo, wheelbase_m)
    tl, tr = e_l * sl, e_r * sr
    dth = (tr - tl) / (e_b * wheelbase_m)
    ds = (tl + tr) / 2
    th = run.true_start[2] + np.concatenate(([0.0], np.cumsum(dth)))
    mid = th[:-1] + dth / 2
    return (
        run.true_start[0] + float(np.sum(ds * np.cos(mid))),
        run.true_start[1] + float(np.sum(ds * np.sin(mid))),
    )


def _return_errors(
    runs: Sequence[SquareRun], wheelbase_m: float, e_l: float, e_r: float, e_b: float
) -> FloatArray:
    """Per run: predicted true end minus where the corrected odometry would have ended [m].

    With the factors that make the odometry true, the predicted true end is the measured one.
    """
    out = []
    for run in runs:
        px, py = replay(run, wheelbase_m, e_l, e_r, e_b)
        out += [px - run.true_end[0], py - run.true_end[1]]
    return np.asarray(out, dtype=np.float64)


def _closing(run: SquareRun) -> float:
    return math.hypot(run.true_end[0] - run.true_start[0], run.true_end[1] - run.true_start[1])


def fit_umbmark(runs: Sequence[SquareRun], wheelbase_m: float, scale: float = 1.0) -> Corrections:
    """Fit e_right / e_left and e_wheelbase to UMBmark runs (both directions needed).

    Parameters
    ----------
    runs : sequence of SquareRun
        At least one clockwise and one counter-clockwise run.
    wheelbase_m : float
        The wheelbase the odometry used in these runs [m].
    scale : float
        The mean travel scale (e_l + e_r) / 2, from `fit_straight` (1: keep it).

    Raises
    ------
    ValueError
        Fewer than two runs, a run shorter than two poses, or a fit that does not converge.
    """
    if len(runs) < 2:
        raise ValueError("UMBmark needs runs in both directions (at least 2)")
    for run in runs:
        if len(run.odo) < 2:
            raise ValueError("a run has fewer than two odometry poses")

    def residual(u: FloatArray) -> FloatArray:
        ratio, e_b = float(u[0]), float(u[1])
        e_l = 2 * scale / (1 + ratio)
        return _return_errors(runs, wheelbase_m, e_l, ratio * e_l, e_b)

    sol = least_squares(residual, x0=np.array([1.0, 1.0]), bounds=([0.8, 0.8], [1.25, 1.25]))
    if not sol.success:
        raise ValueError(f"the UMBmark fit did not converge: {sol.message}")
    ratio, e_b = float(sol.x[0]), float(sol.x[1])
    e_l = 2 * scale / (1 + ratio)
    after = residual(sol.x).reshape(-1, 2)
    return Corrections(
        e_left=e_l,
        e_right=ratio * e_l,
        e_wheelbase=e_b,
        return_errors_before=tuple(_closing(r) for r in runs),
        return_errors_after=tuple(float(math.hypot(*xy)) for xy in after),
    )


def fit_straight(believed_m: float, true_m: float) -> float:
    """The mean travel scale (e_l + e_r) / 2 from one straight run: true / believed distance.

    Raises
    ------
    ValueError
        A distance that is not positive and finite, or a scale outside the firmware's
        correction range (0.9 .. 1.1: a wrong measurement, not a calibration).
    """
    for name, v in (("believed", believed_m), ("measured", true_m)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"the {name} distance must be a positive number, got {v}")
    s = true_m / believed_m
    if not 0.9 <= s <= 1.1:
        raise ValueError(
            f"measured {true_m:.3f} m where the odometry says {believed_m:.3f} m: a scale of "
            f"{s:.3f}, outside 0.9..1.1; check the measurement (or wheel_diameter)"
        )
    return s
