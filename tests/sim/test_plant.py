"""Plant model: the motor's first-order response, friction, exact kinematics, encoders."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fuzzydrive_sim.plant import PRESETS, Plant, RobotParams, apply_disturbance


def plant(
    params: RobotParams | None = None, seed: int = 1, physics_hz: int = 0, traction: bool = False
) -> Plant:
    """A plant; with perfect grip unless ``traction`` (the kinematic tests' exact results
    assume the wheels never slip)."""
    p = params if params is not None else apply_disturbance(RobotParams(), "nominal")
    p = replace(p, traction=replace(p.traction, enabled=traction))
    if physics_hz:
        p = replace(p, sim=replace(p.sim, physics_hz=physics_hz))
    return Plant(p, np.random.Generator(np.random.PCG64(seed)))


def test_open_loop_step_matches_first_order_response() -> None:
    pl = plant()
    m = pl.p.motor
    duty = 180
    v = duty / 255 * (pl.p.driver.supply_v - pl.p.driver.effective_drop_v)
    k = m.no_load_rpm * 2 * math.pi / 60 / (m.rated_voltage_v - m.coulomb_v)
    w_ss = k * (v - m.coulomb_v)
    for n in range(1, 51):
        pl.advance(duty, duty)
        t = n * 0.02
        expected = w_ss * (1 - math.exp(-t / m.tau_s))
        assert pl.omega[0] == pytest.approx(expected, rel=1e-9)
        # wheel angle: the integral of the response
        phi = w_ss * (t - m.tau_s * (1 - math.exp(-t / m.tau_s)))
        assert pl.phi[1] == pytest.approx(phi, rel=1e-9)
    # the encoders see the same response, to one count
    counts = pl.encoder_counts()
    expected_counts = pl.phi[0] / (2 * math.pi) * 360
    assert abs(counts[0] - expected_counts) <= 1.0


def test_no_load_speed_at_rated_voltage() -> None:
    p = apply_disturbance(RobotParams(), "nominal")
    p = replace(p, driver=replace(p.driver, type="ideal"))
    pl = plant(p)
    for _ in range(100):
        pl.advance(255, 255)
    assert pl.omega[0] * 60 / (2 * math.pi) == pytest.approx(350.0, rel=1e-6)


def test_static_friction_holds_below_breakaway() -> None:
    pl = plant()
    duty = int(pl.p.motor.static_v / pl.v_full * 255)  # just below breakaway
    for _ in range(50):
        pl.advance(duty, -duty)
    assert pl.encoder_counts() == (0, 0)
    assert pl.pose() == (0.0, 0.0, 0.0)


def _ode_reference(
    pl: Plant, v: float, w0: float, t_end: float, n: int = 200000
) -> tuple[float, float]:
    """Fine explicit integration of the motor ODE with Coulomb/static friction."""
    m = pl.p.motor
    k = pl.k_rad_s_v[0]
    h = t_end / n
    w, phi = w0, 0.0
    for _ in range(n):
        if w == 0.0 and abs(v) <= m.static_v:
            continue
        s = math.copysign(1.0, w) if w != 0.0 else math.copysign(1.0, v)
        w_new = w + h * (k * (v - m.coulomb_v * s) - w) / m.tau_s
        if w != 0.0 and w_new * w < 0.0 and abs(v) <= m.static_v:
            w_new = 0.0
        phi += 0.5 * (w + w_new) * h
        w = w_new
    return w, phi


@pytest.mark.parametrize(("duty_a", "duty_b"), [(200, -200), (200, 0), (200, 20), (-150, 100)])
def test_stop_and_reversal_within_a_tick_are_exact(duty_a: int, duty_b: int) -> None:
    pl = plant()
    for _ in range(20):
        pl.advance(duty_a, duty_a)
    w0 = float(pl.omega[0])
    phi0 = float(pl.phi[0])
    pl.advance(duty_b, duty_b)
    w_ref, dphi_ref = _ode_reference(pl, pl.duty_to_voltage(duty_b), w0, 0.02)
    assert pl.omega[0] == pytest.approx(w_ref, abs=2e-3)
    assert pl.phi[0] - phi0 == pytest.approx(dphi_ref, abs=2e-5)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_fast_path_equals_general_path(preset: str) -> None:
    p = apply_disturbance(RobotParams(), preset)
    a = Plant(p, np.random.Generator(np.random.PCG64(4)))
    b = Plant(p, np.random.Generator(np.random.PCG64(4)))
    b._force_general = True
    rng = np.random.default_rng(9)
    duties = (0, 0)
    for k in range(1500):
        if k % 40 == 0:
            duties = (int(rng.integers(-255, 256)), int(rng.integers(-255, 256)))
        a.advance(*duties)
        b.advance(*duties)
    assert np.allclose(a.pose(), b.pose(), atol=1e-9, rtol=0)
    assert a.encoder_counts() == b.encoder_counts()


def test_diameter_error_drives_the_predicted_arc() -> None:
    """Equal motors, right wheel 1 % larger: an exact arc of curvature 2 dr / (b (r_l + r_r))."""
    p = apply_disturbance(RobotParams(), "nominal")
    p = replace(p, wheels=replace(p.wheels, diameter_error_right=0.01))
    pl = plant(p)
    for _ in range(250):
        pl.advance(120, 120)
    phi = float(pl.phi[0])
    assert pl.phi[1] == phi
    r_l, r_r = pl.r_m
    b = pl.b_m
    theta = (r_r - r_l) * phi / b
    radius = b / 2 * (r_l + r_r) / (r_r - r_l)
    x, y, th = pl.pose()
    assert th == pytest.approx(theta, rel=1e-9)
    assert x == pytest.approx(radius * math.sin(theta), rel=1e-9)
    assert y == pytest.approx(radius * (1 - math.cos(theta)), rel=1e-9)
    # and the encoders cannot tell: equal counts
    c = pl.encoder_counts()
    assert abs(c[0] - c[1]) <= 1


def test_physics_rate_does_not_change_exact_results() -> None:
    p = apply_disturbance(RobotParams(), "odobias")
    a = plant(p, physics_hz=1000)
    b = plant(p, physics_hz=10000)
    for k in range(500):
        d = (150, 90) if k < 250 else (-60, 200)
        a.advance(*d)
        b.advance(*d)
    # heading and wheel angles are exact; positions are arcs per substep (curvature varies
    # within a substep while the motors accelerate): second order in the substep
    assert a.pose()[2] == pytest.approx(b.pose()[2], abs=1e-12)
    assert np.allclose(a.pose()[:2], b.pose()[:2], atol=1e-6, rtol=0)


def test_slip_shortens_travel_and_lateral_skid_goes_outward() -> None:
    base = apply_disturbance(RobotParams(), "nominal")
    slip = replace(base, slip=replace(base.slip, longitudinal_mean=0.05))
    a, b = plant(base), plant(slip)
    for _ in range(100):
        a.advance(150, 150)
        b.advance(150, 150)
    assert b.x_m == pytest.approx(0.95 * a.x_m, rel=1e-9)
    skid = replace(base, slip=replace(base.slip, lateral_gain_s=0.05))
    c, d = plant(base), plant(skid)
    for _ in range(50):  # a left turn
        c.advance(80, 200)
        d.advance(80, 200)
    # outward = away from the turn's centre, at (0, R) to the left of the start
    v_l, v_r = c.wheel_speed_mm_s()
    radius = c.b_m / 2 * (v_r + v_l) / (v_r - v_l)
    rc = math.hypot(c.x_m, c.y_m - radius)
    rd = math.hypot(d.x_m, d.y_m - radius)
    assert rd > rc


def test_encoder_random_phase_and_counts_per_rev() -> None:
    pl = plant()
    assert 0.0 <= pl.enc_phase[0] < 1.0
    assert pl.enc_phase[0] != pl.enc_phase[1]
    p4 = replace(pl.p, encoder=replace(pl.p.encoder, decoding=4, random_phase=False))
    q = Plant(p4, np.random.Generator(np.random.PCG64(1)))
    q.phi[:] = 2 * math.pi * 3
    assert q.encoder_counts() == (3 * 1440, 3 * 1440)
    q.phi[:] = -2 * math.pi
    assert q.encoder_counts() == (-1440, -1440)


def test_same_seed_same_trajectory() -> None:
    p = apply_disturbance(RobotParams(), "all")
    a, b, c = plant(p, seed=7), plant(p, seed=7), plant(p, seed=8)
    for _ in range(300):
        for q in (a, b, c):
            q.advance(140, 160)
    assert a.pose() == b.pose()
    assert a.pose() != c.pose()


@pytest.mark.parametrize(
    ("fault", "counts"),
    [
        ({}, lambda lt, rt: (lt, rt)),  # the correctly wired robot
        ({"motors_swapped": True}, lambda lt, rt: (rt, lt)),
        ({"motor_left_reversed": True}, lambda lt, rt: (-lt, rt)),
        ({"motor_right_reversed": True}, lambda lt, rt: (lt, -rt)),
        ({"encoders_swapped": True}, lambda lt, rt: (rt, lt)),
        ({"encoder_left_reversed": True}, lambda lt, rt: (-lt, rt)),
        ({"encoder_right_reversed": True}, lambda lt, rt: (lt, -rt)),
        ({"encoder_left_dead": True}, lambda lt, rt: (0, rt)),
        ({"encoder_right_dead": True}, lambda lt, rt: (lt, 0)),
    ],
    ids=lambda v: next(iter(v), "correct") if isinstance(v, dict) else "",
)
def test_wiring_faults_act_where_the_wires_are(fault: dict[str, bool], counts: object) -> None:
    """Left motor forward at 200, right at 100, for 0.5 s: what the firmware's inputs count."""
    base = apply_disturbance(RobotParams(), "nominal")
    base = replace(base, encoder=replace(base.encoder, random_phase=False))
    good, wired = plant(base), plant(replace(base, wiring=replace(base.wiring, **fault)))
    for _ in range(25):
        good.advance(200, 100)
        wired.advance(200, 100)
    left, right = good.encoder_counts()
    assert left > right > 100  # the left wheel turned faster
    want = counts(left, right)  # type: ignore[operator]
    got = wired.encoder_counts()
    # a wheel turning backwards counts floor(-x) = -floor(x) - 1 where the other counts floor(x)
    assert all(abs(g - w) <= 1 for g, w in zip(got, want, strict=True)), (got, want)


def test_wiring_from_a_robot_file_and_an_override() -> None:
    from fuzzydrive_sim.robotfile import RobotFileError, parse_override, validate

    p = validate({"wiring": {"motor_left_reversed": True}})
    assert p.wiring.motor_left_reversed and not p.wiring.motors_swapped
    section, key, value = parse_override("wiring.encoder_right_dead=true")
    assert validate({section: {key: value}}).wiring.encoder_right_dead
    with pytest.raises(RobotFileError, match=r"wiring\.motors_swapped"):
        validate({"wiring": {"motors_swapped": 1}})
