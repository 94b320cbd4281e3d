"""Safety state machine through the protocol: boot disarmed, arm, e-stop, faults, timeouts."""

from __future__ import annotations

from fuzzydrive.native import Core
from fuzzydrive.protocol import DEFAULT, is_boot_hello

from .helpers import IdealPlant, Session, param_id


def _step_n(core: Core, n: int, enc: tuple[int, int] = (0, 0)) -> list[tuple[int, int]]:
    return [core.step(*enc) for _ in range(n)]


def test_boot_disarmed_with_hello() -> None:
    s = Session()
    assert [m.name for m in s.boot] == ["HELLO"]
    hello = s.boot[0]
    assert hello["loop_rate_hz"] == 50
    assert hello["flags"] & 0x01  # empty EEPROM: defaults
    assert is_boot_hello(hello)  # the boot HELLO: the frame sequence starts here
    (reply,) = s.send("HELLO_REQUEST")
    assert reply.name == "HELLO" and not is_boot_hello(reply)  # answers a request: reply flag
    assert reply["flags"] == hello["flags"] | DEFAULT.enums["HelloFlags"]["REPLY"]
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
    # the host goes silent for longer than the default host_timeout: off, on purpose
    assert s.reply("PARAM_SET", id=param_id("host_timeout"), value=0).name == "ACK"
    s.read()
    plant = IdealPlant(s.core)
    plant.tick()
    s.reply("ARM")
    s.reply("TWIST", v_mm_s=200, omega_mrad_s=500)
    # a real-ish plant would leave wheel-PI integral; force some by stalling the encoders
    for _ in range(5):
        s.core.step(0, 0)
    # (the right wheel: its target is positive throughout; the left one's changes sign as the
    # turn and the speed ramp up, so its integral may pass through 0)
    assert s.core.state()["wheel_i_r_q15"] != 0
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


def test_host_timeout_is_on_by_default() -> None:
    # A host that goes silent while the robot drives an endless circle: disarmed after the
    # default 1 s (50 ticks), motors off; still armed just before.
    s = Session()
    s.core.step(0, 0)
    s.reply("ARM")
    s.reply("START_TRAJECTORY", kind=2, speed_mm_s=200, radius_mm=500, length_mm=0, direction=1,
            laps=0, duration_ms=0, offset_x_mm=0, offset_y_mm=0, offset_heading_mrad=0)  # fmt: skip
    plant = IdealPlant(s.core)
    states = [plant.tick() for _ in range(52)]
    armed = [st["state"] == 1 for st in states]
    assert all(armed[:48]) and not armed[-1]
    assert s.core.step(0, 0) == (0, 0)


def _stall_session(**params: int) -> Session:
    s = Session()
    for name, value in {"host_timeout": 0, **params}.items():
        assert s.reply("PARAM_SET", id=param_id(name), value=value).name == "ACK"
    s.core.step(0, 0)
    s.reply("ARM")
    s.reply("TWIST", v_mm_s=300, omega_mrad_s=0)
    assert s.reply("PARAM_SET", id=param_id("twist_timeout"), value=10000).name == "ACK"
    return s


def test_stall_faults_within_stall_time() -> None:
    # Encoders that never count (unplugged) while the wheel PI drives the motors up to full duty:
    # a stall fault, motors off, the code in STATUS and TELEMETRY_DIAG.
    s = _stall_session(stall_time=500, stall_duty=100)
    s.read()
    pwms, states, diags = [], [], []
    for _ in range(60):
        pwms.append(s.core.step(0, 0))
        states.append(s.core.state()["state"])
        diags += [m for m in s.read() if m.name == "TELEMETRY_DIAG"]  # drained as a UART would
    assert states[-1] == 3 and pwms[-1] == (0, 0)
    first_high = next(i for i, p in enumerate(pwms) if abs(p[0]) >= 100)
    fault_tick = states.index(3)
    # 500 ms = 25 ticks driven at or above stall_duty (counted from the tick after the command)
    assert 24 <= fault_tick - first_high <= 27, (first_high, fault_tick)
    assert all(p == (0, 0) for p in pwms[fault_tick:])
    assert int(diags[-1]["fault"]) == 3  # FaultCode.STALL, sent on the change of state
    status = [m for m in s.send("STATUS_REQUEST") if m.name == "STATUS"]
    assert int(status[0]["fault"]) == 3
    assert s.reply("CLEAR_FAULT").name == "ACK"


def test_no_stall_fault_when_the_wheel_turns_or_the_check_is_off() -> None:
    # The same drive with the wheels following the command (an ideal plant) never faults, and
    # stall_time 0 turns the check off even with dead encoders.
    s = _stall_session()
    plant = IdealPlant(s.core)
    assert all(plant.tick()["state"] == 1 for _ in range(150))
    s = _stall_session(stall_time=0)
    _step_n(s.core, 150)
    assert s.core.state()["state"] == 1


def test_encoder_rate_limit_follows_counts_per_rev_and_v_max() -> None:
    # 1440 counts/rev (x4 decoding of a 360-PPR encoder) at v_max 600 mm/s is ~65 counts a
    # tick: the former fixed limit of 64 faulted below v_max. The derived limit
    # (2 (v_max + omega_max b / 2) at the default limits) lets the wheel reach it and more.
    s = Session()
    for name, value in {"host_timeout": 0, "encoder_cpr": 1440, "twist_timeout": 10000}.items():
        assert s.reply("PARAM_SET", id=param_id(name), value=value).name == "ACK"
    s.core.step(0, 0)
    s.reply("ARM")
    per_tick = 600 / (3.141592653589793 * 85) * 1440 / 50  # counts a tick at v_max
    assert per_tick > 64
    enc = 0.0
    for _ in range(100):
        enc += 1.5 * per_tick  # 1.5 v_max: a fast wheel, not a fault
        s.core.step(int(enc), int(enc))
    assert s.core.state()["state"] == 1
    # 2 x (600 + 3 rad/s x 125 mm) = 1950 mm/s of travel a tick, + 2 counts: beyond it, a fault
    limit = 1950 / (3.141592653589793 * 85) * 1440 / 50 + 2
    s.core.step(int(enc) + int(limit) + 2, int(enc))
    assert s.core.state()["state"] == 3


def test_encoder_rate_limit_saturates_for_a_fine_encoder() -> None:
    # odometry_config's default limit (a 2 m/s wheel, x2), capped where a wheel would travel
    # more than 63 mm in a tick (3.15 m/s: the 16-bit travel and speed formats): 1 count = 0.74 mm
    # at 360 counts/rev, so 2 x 2000 / 50 / 0.742 + 2 = 110 counts, capped at 63 / 0.742 = 84; a
    # 65535-count encoder on a 300 mm wheel asks for 2 x 2000 / 50 / 0.0144 ~ 5,560, capped at
    # 63 / 0.0144 = 4,380: within int16.
    from fuzzydrive.native.core import Odometry

    def faults_at(n: int, **geo: int) -> bool:
        odo = Odometry(**geo)
        odo.update(0, 0)
        odo.update(n, 0)
        return bool(odo.read()["fault"])

    for geo in ({}, {"counts_per_rev": 65535, "wheel_diam_um": 300000}):
        mm = (
            3.141592653589793
            * geo.get("wheel_diam_um", 85000)
            / 1000
            / geo.get("counts_per_rev", 360)
        )
        lim = min(int(2 * 2000 / 50 / mm + 0.5) + 2, int(63 / mm))
        assert not faults_at(lim, **geo) and faults_at(lim + 2, **geo), geo


def test_speeds_at_the_encoder_rate_limit_fit_their_formats() -> None:
    # the fastest a wheel may count without a fault: its speed and the pose's travel are exact
    # (not saturated), for a coarse encoder on a large wheel too
    from fuzzydrive.native.core import Odometry

    for geo in ({}, {"counts_per_rev": 200, "wheel_diam_um": 300000, "wheelbase_um": 500000}):
        odo = Odometry(**geo)
        mm = (
            3.141592653589793
            * geo.get("wheel_diam_um", 85000)
            / 1000
            / geo.get("counts_per_rev", 360)
        )
        n = int(63 / mm)
        odo.update(0, 0)
        odo.update(n, n)
        r = odo.read()
        assert r["fault"] == 0
        assert abs(r["v_l_q3"] / 8 - n * mm * 50) < 0.2, (geo, r)
        assert abs(odo.pose()[0] * 1000 - n * mm) < 0.01


def test_a_fault_aborts_the_running_path_and_rearming_does_not_resume_it() -> None:
    # An encoder fault while an endless circle runs: the path is aborted on the fault's tick
    # (its reference stops), so that after CLEAR_FAULT and ARM the robot stands still instead
    # of chasing the point the circle would have reached meanwhile.
    s = Session()
    s.reply("PARAM_SET", id=param_id("host_timeout"), value=0)
    s.core.step(0, 0)
    s.reply("ARM")
    s.reply("START_TRAJECTORY", kind=2, speed_mm_s=200, radius_mm=500, length_mm=0, direction=1,
            laps=0, duration_ms=0, offset_x_mm=0, offset_y_mm=0, offset_heading_mrad=0)  # fmt: skip
    _step_n(s.core, 5)
    traj = DEFAULT.enums["TrajectoryState"]
    assert s.core.state()["traj_state"] == traj["RUNNING"]
    s.core.step(1000, 0)  # an impossible jump of the left encoder: a fault
    st = s.core.state()
    assert st["state"] == 3 and st["traj_kind"] == 0 and st["traj_state"] == traj["ABORTED"]
    _step_n(s.core, 50, (1000, 0))
    assert s.reply("CLEAR_FAULT").name == "ACK"
    assert s.reply("ARM").name == "ACK"
    assert _step_n(s.core, 20, (1000, 0)) == [(0, 0)] * 20
    assert s.core.state()["traj_kind"] == 0
