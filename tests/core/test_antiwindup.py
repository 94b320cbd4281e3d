"""Anti-windup on the final command: the integrators hold while the command actually applied
(feed-forward or reference plus the PID, at its limit) is saturated, in both loops."""

from __future__ import annotations

from fuzzydrive.native.core import TRAJ_CIRCLE

from .helpers import IdealPlant, Session, param_id


def _session(**params: int) -> Session:
    s = Session()
    for name, value in {"host_timeout": 0, "stall_time": 0, **params}.items():
        assert s.reply("PARAM_SET", id=param_id(name), value=value).name == "ACK"
    s.core.step(0, 0)
    assert s.reply("ARM").name == "ACK"
    return s


def test_wheel_integrator_holds_while_the_feedforward_saturates_the_duty() -> None:
    # A dead band of 255: the feed-forward alone is full duty for any speed. With the wheels
    # held (no counts) the speed error stays positive; the PI output alone is far below its
    # limit, but ff + PI is saturated, so the integral must not grow.
    s = _session(ff_deadband=255, twist_timeout=10000)
    s.reply("TWIST", v_mm_s=300, omega_mrad_s=0)
    for _ in range(100):
        pwm = s.core.step(0, 0)
    st = s.core.state()
    assert pwm == (255, 255)
    assert abs(st["wheel_i_l_q15"]) < 200 and abs(st["wheel_i_r_q15"]) < 200  # one tick's worth


def test_wheel_integrator_still_integrates_below_saturation() -> None:
    # The same held wheels with the default feed-forward: the duty is not saturated at first,
    # so the integral grows (the hold is not simply "never integrate").
    s = _session(twist_timeout=10000)
    s.reply("TWIST", v_mm_s=100, omega_mrad_s=0)
    for _ in range(10):
        s.core.step(0, 0)
    assert s.core.state()["wheel_i_l_q15"] > 1000


def test_outer_integrator_holds_while_the_reference_rate_saturates_omega() -> None:
    # A 100 mm circle at 200 mm/s needs 2 rad/s, above omega_max = 1.5 rad/s: the turn-rate
    # command is saturated by the reference alone. Starting 22 cm outside, the cross-track
    # error asks for more turn in the same direction; the outer integral must hold.
    s = _session(omega_max=1500, i_max=10000)
    plant = IdealPlant(s.core)
    plant.tick()
    s.core.start_trajectory(TRAJ_CIRCLE, speed_mm_s=200, radius_mm=100, direction=1)
    s.core.set_pose(0.0, -0.22, 0.0)
    states = [plant.tick() for _ in range(100)]
    assert all(st["state"] == 1 for st in states)
    assert max(abs(st["omega_cmd_rad_s_q15"]) for st in states) == 1500 * 32768 // 1000
    assert max(abs(st["outer_i_q15"]) for st in states) < 2000
