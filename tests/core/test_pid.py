"""Discrete PID (firmware/core/pid.h) in the outer loop's format: step response on a first-order
plant, anti-windup, bumpless gain change, derivative filter, preload; and the wheel format."""

from __future__ import annotations

import math

import pytest

from fuzzydrive.native.core import Pid

RATE = 50
T = 1.0 / RATE
# OuterPid: e Q15, K_p and K_d Q10 (output per unit e), K_i T Q16, output Q10
Q10 = 1024


def kp_q10(k: float) -> int:
    return round(k * Q10)


def ki_t_q16(ki: float) -> int:
    return round(ki * T * 65536)


def _plant_step(y: float, u: float, tau: float) -> float:
    # exact discretisation of tau y' = -y + u with u held over the period
    a = math.exp(-T / tau)
    return a * y + (1 - a) * u


def test_step_response_matches_discrete_model() -> None:
    # the plant maps the output (Q10) to a Q15 signal: y_q15 = 16 u, so a reference of 0.5
    kp, ki, tau, r = 1.5, 2.0, 0.5, 16384.0
    pid = Pid(i_max=30000, out_max=30000, rate_hz=RATE)
    y_int = y_ref = 0.0
    i_ref = 0.0
    worst = 0.0
    for _ in range(300):
        e_int = round(r - y_int)
        u_int = pid.step(kp_q10(kp), ki_t_q16(ki), 0, e_int)
        y_int = _plant_step(y_int, 32 * u_int, tau)
        # float model of the same law: u = Kp e + I, I += Ki e T (after use in the same step)
        e_ref = (r - y_ref) / 32768
        i_ref += ki * e_ref * T
        u_ref = (kp * e_ref + i_ref) * Q10
        y_ref = _plant_step(y_ref, 32 * u_ref, tau)
        worst = max(worst, abs(y_int - y_ref))
    assert worst < 0.005 * r
    assert abs(y_int - r) < 0.002 * r  # integral action removes the steady-state error


def test_anti_windup_bounds_integral_and_recovers() -> None:
    out_max, i_max = 800, 5000
    pid = Pid(i_max=i_max, out_max=out_max, rate_hz=RATE)
    kp, ki = kp_q10(1.0), ki_t_q16(4.0)
    y = 0.0
    # setpoint out of reach for 5 s: the output saturates
    for _ in range(250):
        u = pid.step(kp, ki, 0, round(16384 - y))
        y = _plant_step(y, 16 * u, 0.3)
        assert abs(pid.integral) <= i_max
        assert abs(u) <= out_max
    wound = pid.integral
    assert wound <= out_max  # conditional integration: no growth once saturated
    # a reachable setpoint: settles without a windup overshoot
    target = 4000.0
    peak = 0.0
    for _ in range(400):
        u = pid.step(kp, ki, 0, round(target - y))
        y = _plant_step(y, 16 * u, 0.3)
        peak = max(peak, y)
    assert abs(y - target) < 0.01 * target
    assert peak < 1.15 * 16 * out_max  # never beyond what the saturated phase reached (+15 %)


def test_the_feedforward_counts_in_the_hold() -> None:
    # ff + PID saturates at cmd_max although the PID alone does not: the integral holds
    pid = Pid(i_max=5000, out_max=5000, rate_hz=RATE)
    for _ in range(50):
        pid.step(0, ki_t_q16(4.0), 0, 8000, ff=3000, cmd_max=3000)
    one_tick = 8000 * ki_t_q16(4.0) / 32 / 65536  # the first step, at the limit, integrates
    assert pid.integral <= math.ceil(one_tick)
    for _ in range(50):
        pid.step(0, ki_t_q16(4.0), 0, 8000, ff=0, cmd_max=3000)
    assert pid.integral > 0
    # the other direction is not held: a negative error integrates down from saturation
    before = pid.integral
    pid.step(0, ki_t_q16(4.0), 0, -8000, ff=3000, cmd_max=3000)
    assert pid.integral < before


def test_bumpless_ki_change() -> None:
    pid = Pid(i_max=30000, out_max=30000, rate_hz=RATE)
    e = 3000
    outs = [pid.step(0, ki_t_q16(0.5), 0, e) for _ in range(100)]
    before = outs[-1]
    after = pid.step(0, ki_t_q16(2.0), 0, e)
    step_inc = 2.0 * (e / 32768) * T * Q10
    assert abs(after - before) <= step_inc + 1  # only the new slope, no jump of the integral
    assert abs(pid.integral - after) <= 1


def test_derivative_filter_first_order() -> None:
    n_milli, kd = 20000, kp_q10(1.0)  # N = 20 1/s: a = N / (N + rate) = 20/70
    pid = Pid(i_max=0, out_max=30000, n_milli=n_milli, rate_hz=RATE)
    a = 20 / 70
    d = 0.0
    target = 10000 / 32768 * Q10  # K_d de in output units
    for _ in range(20):
        u = pid.step(0, 0, kd, 0, de=10000)
        d += a * (target - d)
        assert abs(u - d) <= 3
    unfiltered = Pid(i_max=0, out_max=30000, n_milli=0, rate_hz=RATE)
    assert unfiltered.step(0, 0, kd, 0, de=10000) == math.floor(target + 0.5)  # half up


def test_preload_sets_the_output() -> None:
    pid = Pid(i_max=5000, out_max=5000, rate_hz=RATE)
    pid.preload(kp_q10(2.0), 4096, 1000)  # P = 2.0 * 0.125 = 0.25 rad/s = 256
    assert pid.integral == 1000 - 256
    assert pid.step(kp_q10(2.0), 0, 0, 4096) == 1000
    pid.preload(kp_q10(2.0), 0, 9000)  # beyond i_max: clamped
    assert pid.integral == 5000


def test_gains_at_the_top_of_their_range_do_not_wrap() -> None:
    pid = Pid(i_max=32767, out_max=32767, rate_hz=RATE)
    assert pid.step(65535, 0, 65535, 32767, de=32767) == 32767  # P + D saturate, no wrap
    assert pid.step(65535, 0, 65535, -32768, de=-32768) == -32767
    for _ in range(200):
        pid.step(0, 65535, 0, 32767)
    assert pid.integral == 32767  # the accumulator stops at i_max, no overflow


def test_wheel_format() -> None:
    # WheelPid: e mm/s Q4, K_p duty_q15 per mm/s Q4, K_i T Q8: P = e K_p / 256
    pid = Pid(i_max=32767, out_max=32767, rate_hz=RATE, loop="wheel")
    assert pid.step(16 * 10, 0, 0, 16 * 100) == 10 * 100  # 10 duty_q15 per mm/s, 100 mm/s
    pid = Pid(i_max=32767, out_max=32767, rate_hz=RATE, loop="wheel")
    pid.step(0, 256 * 2, 0, 16 * 100)  # K_i T = 2 duty_q15 per mm/s per tick
    assert pid.integral == 200
    with pytest.raises(ValueError, match="loop must be one of"):
        Pid(i_max=0, out_max=0, loop="inner")
