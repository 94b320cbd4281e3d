"""Traction: the friction circle in the plant and the limits derived from a robot file."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive_sim.plant import G_M_S2, Plant, RobotParams, apply_disturbance
from fuzzydrive_sim.robot import traction_limits
from fuzzydrive_sim.robotfile import RobotFileError, load_robot


def plant(grip: bool = False, **traction: float) -> Plant:
    p = apply_disturbance(RobotParams(), "nominal")
    p = replace(p, traction=replace(p.traction, enabled=not grip, **traction))
    return Plant(p, np.random.Generator(np.random.PCG64(3)))


def demand(pl: Plant, a_left: float, a_right: float, v0: float = 0.0) -> None:
    """One traction step in which the wheels' contact points are asked to accelerate by
    ``a_left``, ``a_right`` [m/s^2] from ``v0`` [m/s] (the wheels' speeds set directly)."""
    q = pl.r_m
    t = pl.tick_s
    w0 = (v0 / q[0], v0 / q[1])
    pl.ground_speed = [v0, v0]
    pl.omega[:] = [(v0 + a_left * t) / q[0], (v0 + a_right * t) / q[1]]
    pl._traction(w0, q[0], q[1])


def test_gentle_driving_never_slips_and_matches_perfect_grip() -> None:
    a, b = plant(), plant(grip=True)
    for k in range(400):  # a slow ramp, then a gentle left curve: far inside the circle
        d = min(40 + k, 140)
        duties = (d, d) if k < 200 else (d - 20, d + 20)
        a.advance(*duties)
        b.advance(*duties)
    assert a.slip_ticks == 0
    assert a.pose() == b.pose()
    assert a.encoder_counts() == b.encoder_counts()


def test_a_full_duty_step_slips_and_the_robot_lags_its_wheels() -> None:
    a, b = plant(), plant(grip=True)
    a_lim = a.p.traction.mu * a.p.traction.drive_weight_fraction * G_M_S2
    gained = []
    for _ in range(25):  # 0.5 s: 255 from rest asks ~20 m/s^2, the tyres give 4.7
        u0 = a.ground_speed[0]
        a.advance(255, 255)
        b.advance(255, 255)
        gained.append(a.ground_speed[0] - u0)
    assert a.slip_ticks > 0
    # the wheels (and the encoders) turn the same, the robot travels less
    assert a.encoder_counts() == b.encoder_counts()
    assert 0.0 < a.x_m < b.x_m - 0.01
    # the contact points gain at most mu f g per second, and do while slipping
    assert max(gained) <= a_lim * a.tick_s * (1 + 1e-9)
    assert max(gained) == pytest.approx(a_lim * a.tick_s, rel=1e-9)


def test_a_too_fast_turn_slides_outward() -> None:
    a, b = plant(mu=0.3), plant(grip=True)
    for k in range(150):  # spin up slowly to a fast, tight left turn (a_c above mu f g)
        d = min(30 + 2 * k, 255)
        a.advance(d // 8, d)
        b.advance(d // 8, d)
    assert a.slip_ticks > 0
    # outward of a left turn is to the robot's right: the slide speed goes negative
    assert a.slide_speed < 0.0
    assert a.pose() != b.pose()


def test_the_friction_circle_limits_exactly() -> None:
    """Linear acceleration up to mu f g grips, beyond slips; yaw up to its share too."""
    pl = plant()
    a_lim = pl.p.traction.mu * pl.p.traction.drive_weight_fraction * G_M_S2
    demand(pl, 0.999 * a_lim, 0.999 * a_lim)
    assert not pl.traction_slipping
    pl = plant()
    demand(pl, 1.01 * a_lim, 1.01 * a_lim)
    assert pl.traction_slipping
    # the transmitted acceleration is the limit
    assert sum(pl.ground_speed) / 2 == pytest.approx(a_lim * pl.tick_s, rel=1e-9)
    # pure rotation: each wheel pushes I alpha / b; the limit is F_max b / I
    tp = pl.p.traction
    alpha_lim = tp.wheel_force_max_n * pl.b_m / tp.yaw_inertia_kg_m2
    for k, slips in ((0.99, False), (1.01, True)):
        pl = plant()
        da = k * alpha_lim * pl.b_m
        demand(pl, -da / 2, da / 2)
        assert pl.traction_slipping is slips


def test_limits_from_a_robot_file(tmp_path: Path) -> None:
    f = tmp_path / "r.toml"
    f.write_text(
        "[wheels]\nwheelbase_mm = 300.0\n"
        "[traction]\nmu = 1.0\nmass_kg = 2.0\ndrive_weight_fraction = 0.5\n"
        "yaw_inertia_kg_m2 = 0.04\n"
    )
    lim = traction_limits(str(f))
    assert lim.accel_max_m_s2 == pytest.approx(1.0 * 0.5 * G_M_S2 / 2, rel=1e-12)
    assert lim.alpha_max_rad_s2 == pytest.approx(1.0 * 0.5 * 2.0 * G_M_S2 * 0.3 / (4 * 0.04))
    assert lim.params() == {
        "accel_max": round(1000 * lim.accel_max_m_s2),
        "omega_rate_max": round(1000 * lim.alpha_max_rad_s2),
    }
    # the paper's robot: the stated defaults
    d = traction_limits(None)
    assert d.accel_max_m_s2 == pytest.approx(0.6 * 0.8 * G_M_S2 / 2)
    assert d.alpha_max_rad_s2 == pytest.approx(0.6 * 0.8 * 1.5 * G_M_S2 * 0.25 / (4 * 0.017))
    assert load_robot().traction == RobotParams().traction
    assert not RobotParams().traction.enabled  # on where asked (the experiments)


def test_both_limits_at_once_stay_inside_the_circle() -> None:
    """The limits split the budget: full linear and full angular acceleration together grip."""
    lim = traction_limits(None)
    pl = plant()
    da = lim.alpha_max_rad_s2 * pl.b_m
    a = 0.999 * lim.accel_max_m_s2
    demand(pl, a - 0.999 * da / 2, a + 0.999 * da / 2)
    assert not pl.traction_slipping
    assert math.isfinite(pl.x_m)


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        ("mu = 0.0", "traction.mu = 0.0: must be in (0, 3]"),
        ("drive_weight_fraction = 1.5", "traction.drive_weight_fraction = 1.5"),
        ("mass_kg = -1.0", "traction.mass_kg = -1.0"),
        ("grip = 1.0", "unknown key traction.grip"),
    ],
)
def test_bad_traction_keys_are_refused(tmp_path: Path, text: str, msg: str) -> None:
    f = tmp_path / "r.toml"
    f.write_text(f"[traction]\n{text}\n")
    with pytest.raises(RobotFileError, match=msg.replace("(", r"\(").replace("]", r"\]")):
        load_robot(f)
