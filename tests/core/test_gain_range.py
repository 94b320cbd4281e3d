"""The outer-loop gains at the top of their parameter ranges (kp_base, ki_base, kd_base 30,
kx_along 20): accepted, carried into the controller without wrapping, and every command stays
within its limit (docs/control-law.md, the state-variable table)."""

from __future__ import annotations

import pytest

from fuzzydrive.native import Core
from fuzzydrive.native.core import Pid
from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive.protocol.trajectory import TrajectorySpec

from .helpers import IdealPlant, param_id

MODES = {"pid": 0, "flc": 1, "hybrid": 2}
GAINS = ("kp_base", "ki_base", "kd_base")


def _core(mode: str, **params: int) -> Core:
    core = Core()
    for name, value in {"controller_mode": MODES[mode], "host_timeout": 0, **params}.items():
        assert core.param_set(param_id(name), value) == 0, name
    assert core.arm()
    return core


def test_the_maxima_are_accepted_and_one_past_refused() -> None:
    core = Core()
    for name, top in {
        "kp_base": 30000,
        "ki_base": 30000,
        "kd_base": 30000,
        "kx_along": 20000,
    }.items():
        assert CODEC.schema.param(name).max == top
        assert core.param_set(param_id(name), top) == 0
        assert core.param_get(param_id(name)) == top
        assert core.param_set(param_id(name), top + 1) == 2  # out of range, unchanged
        assert core.param_get(param_id(name)) == top


@pytest.mark.parametrize("mode", ["pid", "hybrid", "flc"])
def test_outer_gains_at_30_do_not_wrap(mode: str) -> None:
    core = _core(mode, **dict.fromkeys(GAINS, 30000))
    omega_max = round(CODEC.schema.param("omega_max").default / 1000 * 32768)
    i_max = round(CODEC.schema.param("i_max").default / 1000 * 32768)
    plant = IdealPlant(core)
    plant.tick()
    core.start(TrajectorySpec("circle", 0.2, radius_m=0.5, laps=0))
    core.set_pose(0.0, -0.22, 0.0)  # path 22 cm to the left: e_y > 0, turn left
    states = [plant.tick() for _ in range(250)]
    first = states[0]
    assert first["ey_mm_q10"] > 0 and first["omega_fb_q15"] > 0
    for s in states:
        # the scheduled gain is K_base x factor Q13, rounded, saturated at 65535: K_p, K_d in
        # Q10 (30720, exported x 4 as Q12), K_i as K_i T in Q16 (39322, exported x 50 / 16)
        for k, f, base, export in (
            ("kp_q12", "fkp_q13", 30720, lambda g: 4 * g),
            ("ki_q12", "fki_q13", 39322, lambda g: (g * 25) >> 3),
            ("kd_q12", "fkd_q13", 30720, lambda g: 4 * g),
        ):
            expect = export(min(65535, (base * s[f] + 4096) >> 13))
            assert s[k] == (0 if (mode == "flc" and k == "ki_q12") else expect)
        assert abs(s["omega_cmd_rad_s_q15"]) <= omega_max
        assert abs(s["outer_i_q15"]) <= i_max
    if mode == "pid":
        assert {s["kp_q12"] for s in states} == {30 * 4096}


def test_along_track_gain_at_20() -> None:
    # a line ahead of a standing robot: e_x grows, v = v_r + k_x e_x until v_max
    core = _core("pid", kx_along=20000, v_max=2000, accel_max=20000, stall_duty=0)
    core.step(0, 0)
    core.start(TrajectorySpec("line", 0.2, length_m=0.0))
    core.set_pose(-0.005, 0.0, 0.0)  # 5 mm behind the line's start
    v_max = 2000 * 1024
    prev = 0
    states = []
    for _ in range(300):  # 6 s: e_x passes the 1 m clamp
        core.step(0, 0)
        states.append(core.state())
    first = states[0]
    ex_mm = first["ex_mm_q10"] / 1024
    assert 4 < ex_mm < 10
    # below the acceleration limit (400 mm/s a tick) on the first tick: the law itself
    expect = first["ref_v_mm_s_q10"] / 1024 + 20.0 * ex_mm
    assert abs(first["v_cmd_mm_s_q10"] / 1024 - expect) < 0.5
    for s in states:
        assert prev <= s["v_cmd_mm_s_q10"] <= v_max  # ramps up, never wraps
        prev = s["v_cmd_mm_s_q10"]
    assert states[-1]["ex_mm_q10"] > 1000 * 1024  # beyond the e_x clamp
    assert states[-1]["v_cmd_mm_s_q10"] == v_max


@pytest.mark.parametrize("sign", [1, -1])
def test_outer_integral_at_the_largest_gain_and_error(sign: int) -> None:
    # K_i up to 30 x factor (< 4): the scheduled K_i T saturates at 65535 (Q16 per tick: 50 rad/s^2
    # at 50 Hz); at that gain and the largest error the increment (e K_i T) >> 5 fits the
    # accumulator, and the integral stops at i_max (docs/control-law.md)
    pid = Pid(i_max=10 * 1024, out_max=32767)  # the outer loop's format, i_max 10 rad/s
    inc = (sign * 32767 * 65535) >> 5  # Q26
    for n in range(1, 11):
        pid.step(0, 65535, 0, sign * 32767)
        assert pid.integral == (n * inc) >> 16
    for _ in range(400):
        pid.step(0, 65535, 0, sign * 32767)
    assert pid.integral == sign * 10 * 1024
