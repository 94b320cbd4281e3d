"""Safety state machine through the protocol: boot disarmed, arm, e-stop, faults, timeouts."""

from __future__ import annotations

from fuzzydrive.native import Core

from .helpers import IdealPlant, Session, param_id


def _step_n(core: Core, n: int, enc: tuple[int, int] = (0, 0)) -> list[tuple[int, int]]:
    return [core.step(*enc) for _ in range(n)]


def test_boot_disarmed_with_hello() -> None:
    s = Session()
    assert [m.name for m in s.boot] == ["HELLO"]
    hello = s.boot[0]
    assert hello["loop_rate_hz"] == 50
    assert hello["flags"] & 0x01  # empty EEPROM: defaults
    assert s.core.state()["state"] == 0
    assert _step_n(s.core, 10) == [(0, 0)] * 10
    # motion commands are refused while disarmed, and the motors stay off
    assert s.reply("TWIST", v_mm_s=300, omega_mrad_s=0)["code"] == 6  # not_armed
    assert (
        s.reply(
            "START_TRAJECTORY",
            kind=2,
            speed_mm_s=200,
            radius_mm=500,
            length_mm=0,
            direction=1,
            laps=0,
            duration_ms=0,
            offset_x_mm=0,
            offset_y_mm=0,
            offset_heading_mrad=0,
        )["code"]
        == 6
    )
    assert _step_n(s.core, 10) == [(0, 0)] * 10


def test_arm_drive_estop() -> None:
    s = Session()
    s.core.step(0, 0)
    assert s.reply("ARM").name == "ACK"
    assert s.reply("TWIST", v_mm_s=300, omega_mrad_s=0).name == "ACK"
    pwm = _step_n(s.core, 10)[-1]
    assert pwm[0] > 0 and pwm[1] > 0
    assert s.reply("ESTOP").name == "ACK"
    assert s.core.state()["state"] == 2
    assert _step_n(s.core, 3)[-1] == (0, 0)
    st = s.core.state()
    assert st["traj_kind"] == 0 and st["outer_i_q15"] == 0 and st["wheel_i_l_q15"] == 0
    # ARM refused until CLEAR_FAULT; CLEAR_FAULT only from estop/fault
    assert s.reply("ARM")["code"] == 5
    assert s.reply("CLEAR_FAULT").name == "ACK"
    assert s.core.state()["state"] == 0
    assert s.reply("CLEAR_FAULT")["code"] == 5
    assert s.reply("ARM").name == "ACK"
    assert s.reply("DISARM").name == "ACK"
    assert _step_n(s.core, 2)[-1] == (0, 0)


def test_twist_timeout_zeroes_targets_and_integrators() -> None:
    s = Session()
    assert s.reply("PARAM_SET", id=param_id("twist_timeout"), value=200).name == "ACK"
    s.read()
    plant = IdealPlant(s.core)
    plant.tick()
    s.reply("ARM")
    s.reply("TWIST", v_mm_s=200, omega_mrad_s=500)
    # a real-ish plant would leave wheel-PI integral; force some by stalling the encoders
    for _ in range(5):
        s.core.step(0, 0)
    assert s.core.state()["wheel_i_l_q15"] != 0
    for _ in range(6):  # 11 ticks > 200 ms since the TWIST
        s.core.step(0, 0)
    st = s.core.state()
    assert st["traj_state"] == 3  # timeout
    assert st["tw_v_target_mm_s_q10"] == 0 and st["tw_w_target_rad_s_q15"] == 0
    for _ in range(60):
        plant.tick()
    st = s.core.state()
    assert st["tw_v_mm_s_q10"] == 0 and st["tw_w_rad_s_q15"] == 0  # ramped to zero
    assert st["vl_target_mm_s_q10"] == 0 and st["vr_target_mm_s_q10"] == 0
    assert st["outer_i_q15"] == 0 and st["wheel_i_l_q15"] == 0 and st["wheel_i_r_q15"] == 0
    assert (st["pwm_l"], st["pwm_r"]) == (0, 0)
    assert st["state"] == 1  # still armed


def test_timeout_clears_integrators_on_the_tick() -> None:
    core = Core()
    core.param_set(param_id("twist_timeout"), 300)
    core.arm()
    core.step(0, 0)
    core.start_trajectory(4, speed_mm_s=0)
    core.twist(300, 0)
    before = 0
    for _ in range(20):
        core.step(0, 0)  # stalled wheels: the PI integrates
        st = core.state()
        if st["traj_state"] == 3:
            break
        before = st["wheel_i_l_q15"]
    assert st["traj_state"] == 3
    # cleared on the timeout tick: what is left is at most this tick's own increment
    assert before > 5000
    assert 0 <= st["wheel_i_l_q15"] < before / 3


def test_encoder_jump_faults() -> None:
    s = Session()
    s.core.step(0, 0)
    s.reply("ARM")
    s.core.step(1000, 0)
    assert s.core.state()["state"] == 3
    assert s.core.step(1000, 0) == (0, 0)
    assert s.reply("ARM")["code"] == 5
    assert s.reply("CLEAR_FAULT").name == "ACK"
    s.core.step(1000, 0)
    assert s.core.state()["state"] == 0


def test_host_timeout_disarms() -> None:
    s = Session()
    s.reply("PARAM_SET", id=param_id("host_timeout"), value=100)
    s.core.step(0, 0)
    s.reply("ARM")
    _step_n(s.core, 4)
    assert s.core.state()["state"] == 1
    _step_n(s.core, 2)
    assert s.core.state()["state"] == 0


def test_overrun_storm_faults() -> None:
    s = Session()
    s.core.step(0, 0)
    s.reply("ARM")
    for _ in range(9):
        s.core.step(0, 0, prev_exec_us=25000)
    assert s.core.state()["state"] == 1
    s.core.step(0, 0, prev_exec_us=25000)
    assert s.core.state()["state"] == 3
    assert s.core.state()["tick_overruns"] == 10
