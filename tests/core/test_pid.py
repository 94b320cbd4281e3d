"""Discrete PID (firmware/core/pid.h): step response on a first-order plant, anti-windup,
bumpless gain change, derivative filter."""

from __future__ import annotations

import math

from fuzzydrive.native.core import Pid

RATE = 50
T = 1.0 / RATE
Q12 = 4096


def _plant_step(y: float, u: float, tau: float) -> float:
    # exact discretisation of tau y' = -y + u with u held over the period
    a = math.exp(-T / tau)
    return a * y + (1 - a) * u


def test_step_response_matches_discrete_model() -> None:
    kp, ki, tau, r = 1.5, 2.0, 0.5, 16384.0
    pid = Pid(i_max=60000, out_max=60000, rate_hz=RATE)
    y_int = y_ref = 0.0
    i_ref = 0.0
    worst = 0.0
    for _ in range(300):
        e_int = round(r - y_int)
        u_int = pid.step(round(kp * Q12), round(ki * Q12), 0, e_int)
        y_int = _plant_step(y_int, u_int, tau)
        # float model of the same law: u = Kp e + I, I += Ki e T (after use in the same step)
        e_ref = r - y_ref
        i_ref += ki * e_ref * T
        u_ref = kp * e_ref + i_ref
        y_ref = _plant_step(y_ref, u_ref, tau)
        worst = max(worst, abs(y_int - y_ref))
    assert worst < 0.005 * r
    assert abs(y_int - r) < 0.002 * r  # integral action removes the steady-state error


def test_anti_windup_bounds_integral_and_recovers() -> None:
    out_max, i_max = 8000, 20000
    pid = Pid(i_max=i_max, out_max=out_max, rate_hz=RATE)
    kp, ki = round(1.0 * Q12), round(4.0 * Q12)
    y = 0.0
    # setpoint out of reach for 5 s: the output saturates
    for _ in range(250):
        u = pid.step(kp, ki, 0, round(16384 - y))
        y = _plant_step(y, u, 0.3)
        assert abs(pid.integral) <= i_max
        assert abs(u) <= out_max
    wound = pid.integral
    assert wound <= out_max  # conditional integration: no growth once saturated
    # a reachable setpoint: settles without a windup overshoot
    target = 4000.0
    peak = 0.0
    for _ in range(400):
        u = pid.step(kp, ki, 0, round(target - y))
        y = _plant_step(y, u, 0.3)
        peak = max(peak, y)
    assert abs(y - target) < 0.01 * target
    assert peak < 1.15 * 8000  # never beyond what the saturated phase reached (+15 %)


def test_bumpless_ki_change() -> None:
    pid = Pid(i_max=100000, out_max=100000, rate_hz=RATE)
    e = 3000
    outs = [pid.step(0, round(0.5 * Q12), 0, e) for _ in range(100)]
    before = outs[-1]
    after = pid.step(0, round(2.0 * Q12), 0, e)
    step_inc = 2.0 * e * T
    assert abs(after - before) <= step_inc + 2  # only the new slope, no jump of the integral
    assert abs(pid.integral - after) <= 1


def test_derivative_filter_first_order() -> None:
    n_milli, kd = 20000, round(1.0 * Q12)  # N = 20 1/s: a = N / (N + rate) = 20/70
    pid = Pid(i_max=0, out_max=100000, n_milli=n_milli, rate_hz=RATE)
    a = 20 / 70
    d = 0.0
    for _ in range(20):
        u = pid.step(0, 0, kd, 0, de=10000)
        d += a * (10000 - d)
        assert abs(u - d) <= 3
    unfiltered = Pid(i_max=0, out_max=100000, n_milli=0, rate_hz=RATE)
    assert unfiltered.step(0, 0, kd, 0, de=10000) == 10000


def test_backward_difference_when_no_derivative_supplied() -> None:
    pid = Pid(i_max=0, out_max=1 << 30, rate_hz=RATE, in_max=32768)
    kd = Q12
    assert pid.step(0, 0, kd, 100) == 0  # first step: no history
    assert pid.step(0, 0, kd, 120) == 20 * RATE
