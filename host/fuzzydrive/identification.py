"""Motor identification from open-loop duty steps: gain, time constant, friction, dead-band.

The model is the simulator's (docs/simulator.md): a first-order DC gear motor on each wheel,
``tau dw/dt = k (V - V_c sgn w) - w`` once moving, stuck while ``|V| <= V_s``, with the
armature voltage ``V = duty / 255 x V_full`` (``V_full`` = supply minus the bridge drop). From
steps at several duties of one wheel:

* each step's wheel *angle* (the encoder counts, so one count of quantisation is negligible
  over a step) is fitted with ``w_ss (t - t0 - tau (1 - exp(-(t - t0) / tau)))``;
* the steady speeds against the voltage give the gain k (slope) and the Coulomb voltage V_c
  (intercept);
* the lowest duty that turned the wheel and the highest that did not bracket the breakaway
  voltage V_s (the dead-band).

`robot_file_text` writes what was found as a robot file for the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

__all__ = ["MotorFit", "StepResponse", "fit_motor", "fit_step", "robot_file_text"]

FloatArray = npt.NDArray[np.float64]

#: A step whose wheel turned less than this [rad] did not move it (a few encoder counts).
MOVED_RAD = 0.2


@dataclass(frozen=True)
class StepResponse:
    """One open-loop step of one wheel from standstill.

    Attributes
    ----------
    duty : int
        The step's duty [duty/255], > 0.
    t_s : array
        Sample times from the step's command [s].
    angle_rad : array
        Wheel angle at those times, from the encoder counts [rad] (0 at the step).
    """

    duty: int
    t_s: FloatArray
    angle_rad: FloatArray


def _first_order_angle(t: FloatArray, w_ss: float, tau: float, t0: float) -> FloatArray:
    s = np.maximum(t - t0, 0.0)
    return w_ss * (s - tau * -np.expm1(-s / tau))


def fit_step(step: StepResponse) -> tuple[float, float, float]:
    """(steady speed [rad/s], time constant [s], dead time [s]) of one step's angle."""
    t, a = step.t_s, step.angle_rad
    if len(t) < 5:
        raise ValueError(f"the step at duty {step.duty} has {len(t)} samples; 5 at least")
    slope = float((a[-1] - a[len(a) // 2]) / max(t[-1] - t[len(t) // 2], 1e-9))
    x0 = np.array([max(slope, 1e-3), 0.05, 0.0])

    def res(u: FloatArray) -> FloatArray:
        return _first_order_angle(t, float(u[0]), float(u[1]), float(u[2])) - a

    sol = least_squares(res, x0, bounds=([0.0, 1e-3, 0.0], [1e4, 5.0, 0.1]))
    return float(sol.x[0]), float(sol.x[1]), float(sol.x[2])


@dataclass(frozen=True)
class MotorFit:
    """What the steps of one wheel show.

    Attributes
    ----------
    k_rad_s_v : float
        Steady speed per armature volt above the Coulomb voltage [rad/s/V].
    tau_s : float
        Mechanical time constant (median over the moving steps) [s].
    coulomb_v : float
        Coulomb friction as armature voltage [V].
    static_v : float
        Breakaway voltage: midway between the highest duty that did not turn the wheel and the
        lowest that did [V].
    deadband_duty : int
        The lowest duty that turned the wheel [duty/255].
    no_load_rpm_at : float
        The no-load speed at the full voltage the fit used [rev/min].
    """

    k_rad_s_v: float
    tau_s: float
    coulomb_v: float
    static_v: float
    deadband_duty: int
    no_load_rpm_at: float


def fit_motor(steps: Sequence[StepResponse], v_full: float) -> MotorFit:
    """Fit one wheel's motor from its steps (``v_full``: the voltage at duty 255 [V]).

    Raises
    ------
    ValueError
        Fewer than two steps that moved the wheel (nothing to fit a line to), or none that
        did not (no dead-band bound): the duties must span both.
    """
    moved: list[StepResponse] = []
    stuck: list[StepResponse] = []
    for s in steps:
        (moved if s.angle_rad[-1] > MOVED_RAD else stuck).append(s)
    if len(moved) < 2:
        raise ValueError(
            f"{len(moved)} of {len(steps)} steps turned the wheel: raise the duties (or check the "
            "motor and its encoder)"
        )
    fits = [fit_step(s) for s in moved]
    volts = np.array([s.duty / 255.0 * v_full for s in moved])
    w_ss = np.array([f[0] for f in fits])
    k, b = np.polyfit(volts, w_ss, 1)
    if k <= 0:
        raise ValueError("the wheel turned slower at higher duties: not a motor response")
    coulomb = float(-b / k)
    lowest = min(s.duty for s in moved)
    below = [s.duty for s in stuck if s.duty < lowest]
    highest_stuck = max(below) if below else 0
    static = (lowest + highest_stuck) / 2 / 255.0 * v_full
    return MotorFit(
        k_rad_s_v=float(k),
        tau_s=float(np.median([f[1] for f in fits])),
        coulomb_v=max(0.0, coulomb),
        static_v=max(static, coulomb, 0.0),
        deadband_duty=lowest,
        no_load_rpm_at=float(k * (v_full - max(0.0, coulomb)) * 60 / (2 * math.pi)),
    )


def robot_file_text(
    left: MotorFit,
    right: MotorFit,
    *,
    name: str,
    supply_v: float,
    driver: str,
    drop_v: float,
    diameter_mm: float,
    wheelbase_mm: float,
    counts_per_rev: int,
    source: str,
) -> str:
    """A robot file (TOML) for the simulator from the two wheels' fits and the geometry."""
    k_mean = (left.k_rad_s_v + right.k_rad_s_v) / 2
    coulomb = (left.coulomb_v + right.coulomb_v) / 2
    static = max((left.static_v + right.static_v) / 2, coulomb)
    rated = supply_v - drop_v
    no_load_rpm = k_mean * (rated - coulomb) * 60 / (2 * math.pi)
    tau = (left.tau_s + right.tau_s) / 2
    return f"""\
# GENERATED by `fuzzydrive identify` from {source}.
# Identified from open-loop duty steps of each wheel; geometry from the robot's parameters.
# Disturbances (slip, calibration errors) are not identified: add them with --disturbance.
name = "{name}"

[motor]
rated_voltage_v = {rated:.3f}   # [V] the full voltage of the steps (supply - bridge drop)
no_load_rpm = {no_load_rpm:.2f}   # [rev/min] at rated_voltage_v, from the steady speeds
# left / right: time constant {left.tau_s:.4f} / {right.tau_s:.4f} s, Coulomb voltage
# {left.coulomb_v:.3f} / {right.coulomb_v:.3f} V, lowest duty that turned the wheel
# {left.deadband_duty} / {right.deadband_duty}
tau_s = {tau:.4f}   # [s] mean of the two wheels' time constants
coulomb_v = {coulomb:.3f}   # [V] Coulomb friction
static_v = {static:.3f}   # [V] breakaway voltage
gain_left = {left.k_rad_s_v / k_mean:.4f}
gain_right = {right.k_rad_s_v / k_mean:.4f}

[driver]
type = "{driver}"
supply_v = {supply_v:.3f}
drop_v = {drop_v:.3f}

[wheels]
diameter_mm = {diameter_mm:.3f}
wheelbase_mm = {wheelbase_mm:.3f}

[encoder]
ppr = {counts_per_rev}
decoding = 1
"""
