"""The real firmware ELF in simavr: boot, arming, motors, encoders, safety, link errors, EEPROM."""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT, is_boot_hello
from fuzzydrive_sim.simavr import SimAVR

from .conftest import make
from .fwlink import FwLink

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

ROOT = Path(__file__).resolve().parents[2]
# Uno pins (firmware/uno/pins.h), AVR names.
ENC_L = ("D2", "D4")
ENC_R = ("D3", "D7")
DIR_L1, DIR_L2, DIR_R1, DIR_R2 = 0, 1, 2, 4  # PORTB bits
COM0A1, COM0B1 = 7, 5
WHEEL_MM = 85.0
COUNTS_PER_REV = 360  # x4 decoding >> 2 (FD_ENC_REPORT_SHIFT)


def gain_table_hash() -> int:
    text = (ROOT / "firmware" / "generated" / "gain_table.h").read_text()
    m = re.search(r"kTableHash32\s*=\s*0x([0-9a-fA-F]+)", text)
    assert m, "kTableHash32 not found in gain_table.h"
    return int(m.group(1), 16)


def motors(sim: SimAVR) -> dict[str, int]:
    portb = sim.read("PORTB")
    tccr = sim.read("TCCR0A")
    return {
        "ocr_l": sim.read("OCR0A"),
        "ocr_r": sim.read("OCR0B"),
        "on_l": (tccr >> COM0A1) & 1,
        "on_r": (tccr >> COM0B1) & 1,
        "l1": (portb >> DIR_L1) & 1,
        "l2": (portb >> DIR_L2) & 1,
        "r1": (portb >> DIR_R1) & 1,
        "r2": (portb >> DIR_R2) & 1,
    }


def stopped(m: dict[str, int]) -> bool:
    return m["on_l"] == 0 and m["on_r"] == 0 and m["l1"] + m["l2"] + m["r1"] + m["r2"] == 0


def test_boot_hello_identifies_the_build(fw: FwLink) -> None:
    h = fw.hello
    assert h is not None
    assert h["schema_hash"] == DEFAULT.schema.hash32
    assert h["gain_table_hash"] == gain_table_hash()
    assert h["loop_rate_hz"] == 50
    assert (
        h["protocol_version"] == DEFAULT.schema.version
        if hasattr(DEFAULT.schema, "version")
        else True
    )
    rc = DEFAULT.enums["ResetCause"]
    assert h["reset_cause"] == rc["POWER_ON"]
    flags = DEFAULT.enums["BuildFlags"]
    assert h["build_flags"] == flags["DRIVER_L298N"]
    hf = DEFAULT.enums["HelloFlags"]
    assert h["flags"] & hf["SIMULATOR"] == 0  # the real firmware, not the host-built core
    assert h["flags"] & hf["PARAMS_DEFAULTS"]  # blank EEPROM


def test_disarmed_motors_off_and_twist_refused(fw: FwLink) -> None:
    r = fw.command("TWIST", v_mm_s=200, omega_mrad_s=0)
    assert r.name == "NACK"
    assert r["code"] == DEFAULT.enums["NackCode"]["NOT_ARMED"]
    fw.run_ms(60)
    assert stopped(motors(fw.sim))


def test_twist_drives_pwm_in_the_commanded_direction(fw: FwLink) -> None:
    fw.without_encoders()
    fw.ack("ARM")
    fw.ack("TWIST", v_mm_s=300, omega_mrad_s=0)
    fw.run_ms(200)
    m = motors(fw.sim)
    assert m["on_l"] and m["on_r"] and m["ocr_l"] > 0 and m["ocr_r"] > 0, m
    assert (m["l1"], m["l2"], m["r1"], m["r2"]) == (1, 0, 1, 0), m  # forward
    t = fw.diag()
    assert t["pwm_l"] > 0 and t["pwm_r"] > 0

    fw.stream_twist(-300, 0, 800)  # through zero at the acceleration limit
    m = motors(fw.sim)
    assert (m["l1"], m["l2"], m["r1"], m["r2"]) == (0, 1, 0, 1), m  # reverse
    assert m["ocr_l"] > 0 and m["ocr_r"] > 0

    fw.stream_twist(0, 2000, 800)  # turn left: right forward, left back
    m = motors(fw.sim)
    assert (m["l1"], m["l2"], m["r1"], m["r2"]) == (0, 1, 1, 0), m


def test_encoder_rate_reported_as_wheel_speed(fw: FwLink) -> None:
    sim = fw.sim
    sim.quad_config(0, *ENC_L)
    sim.quad_config(1, *ENC_R)
    edges_l, edges_r = 1000.0, -2000.0  # x4 edges/s: 250 and -500 counts/s
    sim.quad_rate(0, edges_l)
    sim.quad_rate(1, edges_r)
    fw.set_param("diag_divider", 1)  # the diagnostic frame every tick: rates are parameters
    fw.run_ms(300)
    samples = [fw.diag(timeout_ms=30) for _ in range(10)]
    mm_per_count = math.pi * WHEEL_MM / COUNTS_PER_REV
    want_l = edges_l / 4 * mm_per_count
    want_r = edges_r / 4 * mm_per_count
    vl = sum(t["v_meas_l_mm_s"] for t in samples) / len(samples)
    vr = sum(t["v_meas_r_mm_s"] for t in samples) / len(samples)
    assert abs(vl - want_l) < 3, (vl, want_l)
    assert abs(vr - want_r) < 3, (vr, want_r)
    assert sim.quad_edges(0) > 0 > sim.quad_edges(1)


def test_estop_stops_the_motors(fw: FwLink) -> None:
    fw.ack("ARM")
    fw.ack("TWIST", v_mm_s=300, omega_mrad_s=0)
    fw.run_ms(200)
    assert not stopped(motors(fw.sim))
    fw.ack("ESTOP")
    fw.run_ms(25)  # the next tick
    assert stopped(motors(fw.sim))
    t = fw.telemetry()
    assert t["state"] == DEFAULT.enums["SafetyState"]["ESTOP"]
    d = fw.diag()
    assert d["pwm_l"] == 0 and d["pwm_r"] == 0
    r = fw.command("TWIST", v_mm_s=300, omega_mrad_s=0)
    assert r.name == "NACK"


def test_twist_timeout_stops_the_motors(fw: FwLink) -> None:
    fw.without_encoders()
    fw.ack("ARM")
    fw.ack("TWIST", v_mm_s=300, omega_mrad_s=0)
    fw.run_ms(200)
    assert not stopped(motors(fw.sim))
    timeout_ms = DEFAULT.schema.param("twist_timeout").default
    # Keep the link alive (STATUS requests) but stop streaming twists.
    for _ in range(int(timeout_ms / 100) + 20):
        fw.send("STATUS_REQUEST")
        fw.run_ms(100)
        if stopped(motors(fw.sim)):
            break
    assert stopped(motors(fw.sim))
    t = fw.diag()
    assert t["pwm_l"] == 0 and t["pwm_r"] == 0


def test_corrupted_frame_is_counted_and_ignored(fw: FwLink) -> None:
    before = fw.status()
    good = bytearray(DEFAULT.encode_frame("ARM", 200))
    good[2] ^= 0x40  # damage a byte inside the frame
    fw.sim.uart_write(bytes(good))
    fw.run_ms(50)
    assert not [m for m in fw.messages if m.name in ("ACK", "NACK") and m["seq"] == 200]
    after = fw.status()
    assert after["crc_errors"] + after["framing_errors"] == (
        before["crc_errors"] + before["framing_errors"] + 1
    )
    assert after["state"] == DEFAULT.enums["SafetyState"]["DISARMED"]  # not armed
    fw.ack("ARM")  # the link still works


def test_param_save_survives_reset(fw: FwLink) -> None:
    pid = fw.param_id("kp_base")
    default = DEFAULT.schema.param("kp_base").default
    fw.ack("PARAM_SET", id=pid, value=default + 321)
    r = fw.command("PARAM_SAVE", timeout_ms=3000)
    assert r.name == "ACK", r.fields
    assert fw.sim.eeprom_read(0, 2) == b"FD"  # magic 0x4446 little-endian
    fw.sim.reset()
    link = FwLink(fw.sim)
    hello = link.boot()
    assert hello["flags"] & DEFAULT.enums["HelloFlags"]["PARAMS_DEFAULTS"] == 0
    link.send("PARAM_GET", id=pid)
    v = link.wait_for(lambda m: m.name == "PARAM_VALUE" and m["id"] == pid)
    assert v["value"] == default + 321
    assert link.status()["param_source"] == DEFAULT.enums["ParamSource"]["EEPROM"]


def test_telemetry_reports_step_time(fw: FwLink) -> None:
    fw.sim.watch_pin("B5")
    fw.run_ms(200)
    edges = fw.sim.edges()
    highs = [(a[0], b[0]) for a, b in itertools.pairwise(edges) if a[1] == 1 and b[1] == 0]
    assert len(highs) >= 8
    t = fw.diag()
    widest_us = max(b - a for a, b in highs) / 16
    # exec_us is TCNT1-timed (0.5 us) around the same code as the D13 pulse.
    assert 0 < t["exec_us"] <= t["exec_max_us"]
    assert abs(t["exec_max_us"] - widest_us) < 0.1 * widest_us + 20


def test_watchdog_resets_a_hung_loop(fw: FwLink, firmware_elf: Path) -> None:
    import subprocess

    syms = subprocess.run(
        ["avr-nm", str(firmware_elf)], check=True, capture_output=True, text=True
    ).stdout
    exit_addr = next(
        int(line.split()[0], 16) for line in syms.splitlines() if line.endswith(" _exit")
    )
    sim = fw.sim
    fw.run_ms(30)
    sim.jump(exit_addr)  # avr-libc's _exit: cli, then an endless loop
    start = sim.cycle
    while sim.reset_count == 0:
        sim.run(16_000)
        assert sim.cycle - start < 16_000 * 600, "no watchdog reset within 600 ms"
    hung_ms = (sim.cycle - start) / 16_000
    assert 100 <= hung_ms <= 200  # WDTO_120MS
    hello = fw.wait_for(lambda m: m.name == "HELLO")
    assert hello["reset_cause"] == DEFAULT.enums["ResetCause"]["WATCHDOG"]


def test_watchdog_resets_when_the_ticks_stop(fw: FwLink) -> None:
    # The main loop keeps running (RX, sleep) but no step completes: the tick interrupt is
    # disabled, as a lost interrupt or a corrupted TIMSK1 would leave it. Only a completed step
    # feeds the watchdog, so the board resets, and comes back disarmed, naming the watchdog,
    # with the motors off.
    sim = fw.sim
    fw.ack("ARM")
    fw.run_ms(40)
    assert fw.telemetry()["state"] == DEFAULT.enums["SafetyState"]["ARMED"]
    sim.write("TIMSK1", 0)  # no more tick interrupts
    start = sim.cycle
    while sim.reset_count == 0:
        # The loop keeps waking and running: a host polling STATUS (a loop-pass kick would
        # keep the watchdog fed by these alone).
        fw.send("STATUS_REQUEST")
        fw.run_ms(10)
        assert sim.cycle - start < 16_000 * 400, "no watchdog reset within 400 ms of the last tick"
    assert (sim.cycle - start) / 16_000 <= 200  # WDTO_120MS after the last kick
    hello = fw.wait_for(lambda m: m.name == "HELLO")
    assert hello["reset_cause"] == DEFAULT.enums["ResetCause"]["WATCHDOG"]
    assert is_boot_hello(hello)  # no reply flag: a host restarts its sequence count here
    fw.send("HELLO_REQUEST")
    reply = fw.wait_for(lambda m: m.name == "HELLO")
    assert not is_boot_hello(reply) and reply["reset_cause"] == hello["reset_cause"]
    assert fw.telemetry()["state"] == DEFAULT.enums["SafetyState"]["DISARMED"]
    d = fw.diag()
    assert d["pwm_l"] == 0 and d["pwm_r"] == 0


def test_simulated_reset_reports_external_reset(fw: FwLink) -> None:
    fw.sim.reset()
    hello = FwLink(fw.sim).boot()
    assert hello["reset_cause"] == DEFAULT.enums["ResetCause"]["EXTERNAL"]


def _symbol(elf: Path, part: str) -> int:
    import subprocess

    syms = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    return next(int(ln.split()[0], 16) & 0xFFFF for ln in syms.splitlines() if part in ln)


def test_step_time_across_the_tick_counter_wrap(fw: FwLink, firmware_elf: Path) -> None:
    # The step is timed as (tick counter u8, TCNT1): a window of 256 ticks x 40000 counts. A
    # step that straddles the tick where the u8 counter wraps 255 -> 0 (possible every 5.12 s
    # on the robot whenever a step starts late in its period, e.g. after a long EEPROM write
    # in feed_rx) must be measured modulo that window, not as a u32 difference (which gives
    # ~4.3e9 counts and saturates exec_us/exec_max_us at 65535).
    sim = fw.sim
    ticks = _symbol(firmware_elf, "g_ticksE")
    fw.run_ms(50)
    sim.run(160_000)  # mid-period: this tick's step is over
    sim.write(ticks, 254)  # the next tick makes it 255
    while not sim.read("PORTB") & 0x20:  # D13 rises right after t0 was read in tick 255
        sim.run(200)
    # The wrap the tick ISR would do if the step overran into the next period (simavr does
    # not reschedule Timer1 on a TCNT1 write, so the counter is moved instead of the timer).
    sim.write(ticks, 0)
    while sim.read("PORTB") & 0x20:
        sim.run(200)
    fw.run_ms(45)  # the next step reports it (exec_us is the previous step's)
    t = fw.diag()
    # One period (the counter advanced a tick) plus the step's own ~0.7 ms.
    assert 20_000 < t["exec_max_us"] < 22_000, t["exec_max_us"]


def test_direct_reversal_coasts_until_the_new_duty_is_loaded(firmware_elf: Path) -> None:
    # OCR0x is double-buffered in fast PWM (loaded at BOTTOM; simavr loads it at once), while
    # COM and the direction pins act immediately. A duty that changes sign without a zero step
    # must coast first (EN low, IN1 = IN2 = 0) and take the new direction only after the
    # overflow that loads the new duty: never the new direction at the old duty, never IN1/IN2
    # swapped while EN is high. The runs are deterministic: one pin recorded per run.
    def run(pin: str) -> tuple[list[tuple[int, int]], list[int]]:
        sim = SimAVR(firmware_elf)
        fw = FwLink(sim)
        fw.boot()
        fw.without_encoders()
        fw.set_param("diag_divider", 1)  # pwm and exec_us every tick
        fw.ack("ARM")
        fw.stream_twist(295, 0, 400)  # 295 is not a multiple of the ramp step: no zero step
        sim.watch_pin(pin)
        fw.stream_twist(-300, 0, 800)
        tel = [m for m in fw.messages if m.name == "TELEMETRY_DIAG"]
        edges = sim.edges()
        sim.close()
        return edges, tel

    (in1, tel), (in2, _), (en, _) = run("B0"), run("B1"), run("D6")
    pwm = [m["pwm_l"] for m in tel]
    rev = next(i for i, (a, b) in enumerate(itertools.pairwise(pwm)) if a > 0 > b)
    # The step does not wait for the overflow: the reversing tick (reported by the next frame)
    # takes no longer than the ticks around it.
    exec_us = [m["exec_us"] for m in tel[rev - 5 : rev + 8]]
    assert max(exec_us) < min(exec_us) + 50, exec_us
    off = next(c for c, level in in1 if level == 0)  # IN1 released
    on = next(c for c, level in in2 if level == 1)  # IN2 set
    assert on > off, "IN1/IN2 swapped in one write"
    assert on - off <= 256 * 64 + 400  # at most one PWM period (977 Hz: prescaler 64)
    before = [level for c, level in en if c <= off]
    assert before and before[-1] == 0, "EN not low when the direction changed"
    assert not [e for e in en if off <= e[0] < on], "EN pulsed during the dead time"
    # ... and it is connected again by the overflow interrupt, not by the next step 20 ms
    # later. (simavr raises TOV0 at BOTTOM, after that BOTTOM's pin update, so the first pulse
    # is one period later than on the chip, where TOV0 is set at TOP.)
    rise = next(c for c, level in en if c > on and level == 1)
    assert rise - on <= 2 * 256 * 64, "the channel was not connected again"


def test_stack_headroom(firmware_elf: Path) -> None:
    # 2 KB of SRAM: .bss/.noinit from 0x100, the stack down from 0x8FF, nothing checks that
    # they never meet on the chip. Paint the gap, run the busy paths (armed with all three
    # controllers, fast encoders, replies, a PARAM_SAVE), and keep a margin for deeper paths
    # and an ISR on top of the deepest one.
    sim = SimAVR(firmware_elf)
    end = max(_symbol(firmware_elf, s) for s in (" fd_mcusr_saved", " fd_r2_saved")) + 1
    for addr in range(end, 0x8F0):  # below the stack the reset vector starts with
        sim.write(addr, 0xA5)
    fw = FwLink(sim)
    fw.boot()
    sim.quad_config(0, *ENC_L)
    sim.quad_config(1, *ENC_R)
    sim.quad_rate(0, 20_000)
    sim.quad_rate(1, -30_000)
    for controller in range(3):
        fw.command("SET_MODE", controller=controller, inner=controller % 2)
        fw.command("CLEAR_FAULT")
        fw.command("ARM")
        fw.stream_twist(300, 500, 300)
        fw.command("DISARM")
    fw.status()
    fw.command("PARAM_SAVE", timeout_ms=3000)
    low = next(a for a in range(end, 0x900) if sim.read(a) != 0xA5)
    assert low - end >= 384, f"{low - end} B between .noinit and the deepest stack"
    assert low < 0x8F0 - 200  # the paint was reached (the measurement measured something)


def test_unplugged_encoders_fault_within_stall_time(fw: FwLink) -> None:
    # The run that used to end "done" with both PWMs at 255: encoders unplugged (no edges), a
    # twist commanded. Within stall_time of the first tick at stall_duty or more, the robot
    # faults (STALL), the motors are off, and the code is in STATUS.
    stall_ms = DEFAULT.schema.param("stall_time").default
    stall_duty = DEFAULT.schema.param("stall_duty").default
    fw.set_param("diag_divider", 1)  # the PWM of every tick
    fw.ack("ARM")
    fw.ack("TWIST", v_mm_s=300, omega_mrad_s=0)
    fault = DEFAULT.enums["SafetyState"]["FAULT"]
    diags = []
    while not diags or diags[-1]["state_code"] != fault:
        for m in fw.run_ms(20):
            if m.name == "TELEMETRY_DIAG":
                diags.append({"pwm": max(abs(m["pwm_l"]), abs(m["pwm_r"])), "state_code": None})
            elif m.name == "TELEMETRY" and diags:
                diags[-1]["state_code"] = m["state"]
        assert len(diags) < 200, "no stall fault within 4 s"
    first_high = next(i for i, d in enumerate(diags) if d["pwm"] >= stall_duty)
    assert (len(diags) - 1 - first_high) * 20 <= stall_ms + 40
    assert stopped(motors(fw.sim))
    st = fw.status()
    assert st["state"] == fault and st["fault"] == DEFAULT.enums["FaultCode"]["STALL"]


@pytest.mark.parametrize("baud", [38400, 57600])
def test_telemetry_fits_a_bluetooth_link(baud: int, harness_lib: Path) -> None:
    # Built for a Bluetooth serial module's baud rate (FD_BAUD), simavr's UART sending at that
    # rate: 5 s armed at 50 Hz with the default telemetry rates, every frame arrives (no seq
    # gap, no TX drop) and the stream stays within 60 % of the link.
    build = f"build/firmware-{baud}"
    make("firmware-elf", FW_DEFS=f"-DFD_BAUD={baud}UL", FW_BUILD=build)
    sim = SimAVR(ROOT / build / "firmware.elf", lib=harness_lib)
    fw = FwLink(sim)
    fw.boot()
    fw.without_encoders()
    fw.set_param("host_timeout", 0)  # the test only listens from here on
    fw.ack("ARM")
    fw.ack("TWIST", v_mm_s=200, omega_mrad_s=500)
    fw.set_param("twist_timeout", 10_000)
    sim.uart_read()
    start = len(fw.messages)
    fw.run_ms(1)
    t0 = sim.uart_tx_total
    fw.run_ms(5000)
    sent = sim.uart_tx_total - t0
    msgs = fw.messages[start:]
    tlm = [m for m in msgs if m.name == "TELEMETRY"]
    assert 249 <= len(tlm) <= 251
    seqs = [m.seq for m in msgs]
    assert all((b - a) & 0xFF == 1 for a, b in itertools.pairwise(seqs)), "a frame was lost"
    assert all(m["dropped_tx"] == 0 for m in msgs if m.name == "TELEMETRY_DIAG")
    assert all(m["state"] == DEFAULT.enums["SafetyState"]["ARMED"] for m in tlm)
    load = 100 * sent * 10 / 5.0 / baud
    assert load <= 60.0, f"{load:.1f} % of {baud} baud"
    sim.close()


def test_silent_host_disarms_after_the_default_host_timeout(fw: FwLink) -> None:
    # The endless circle that kept driving 8 s after the host went silent: with the default
    # host_timeout (1 s) the robot disarms 1 s after the last frame it received, motors off.
    timeout_ms = DEFAULT.schema.param("host_timeout").default
    assert timeout_ms == 1000
    fw.without_encoders()
    fw.ack("ARM")
    fw.ack("START_TRAJECTORY", kind=2, speed_mm_s=200, radius_mm=500, length_mm=0, direction=1,
           laps=0, duration_ms=0, offset_x_mm=0, offset_y_mm=0, offset_heading_mrad=0)  # fmt: skip
    last_frame = fw.sim.cycle  # the ACK came after the robot took the frame
    armed = DEFAULT.enums["SafetyState"]["ARMED"]
    t = fw.telemetry()
    while t["state"] == armed:
        t = fw.telemetry()
        assert fw.sim.cycle - last_frame < 16_000 * 2 * timeout_ms, "still armed after 2 s"
    silent_ms = (fw.sim.cycle - last_frame) / 16_000
    assert timeout_ms - 60 <= silent_ms <= timeout_ms + 60
    assert t["state"] == DEFAULT.enums["SafetyState"]["DISARMED"]
    assert t["traj_state"] == DEFAULT.enums["TrajectoryState"]["ABORTED"]
    fw.run_ms(30)
    assert stopped(motors(fw.sim))
