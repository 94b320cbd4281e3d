"""Lock step: the firmware in simavr and the host-built core send the same messages.

The AVR build (avr-gcc, LTO) and the host build of the same C++ core must be
bit-identical: that is what lets the simulator stand in for the robot. Both are driven through
one scenario of commands and encoder motion; every message either side sends (telemetry at 50 Hz,
ACK/NACK, PARAM_VALUE) must decode to the same fields. Only the measured step time (exec_us,
exec_max_us) may differ, and HELLO/STATUS, which name the build.

Encoder edges are injected between steps as quadrature pin changes (the firmware's ISRs decode
them); the count the step reads is known exactly, so the host core gets the same input. The wheel
motion follows the PWM the core commands, with a seeded disturbance, so the closed loop visits
large errors, saturation, every controller and inner mode, and the gain table off its grid nodes.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import pytest

from fuzzydrive.native.core import Core
from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive_sim.simavr import SimAVR

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

# (A, B) levels of the forward sequence 00 -> 10 -> 11 -> 01 (A leads B), as the encoder ISR
# decodes it (firmware/uno/encoder.cpp).
PHASES = ((0, 0), (1, 0), (1, 1), (0, 1))
PINS = (("D2", "D4"), ("D3", "D7"))  # left (INT0 + PD4), right (INT1 + PD7): firmware/uno/pins.h
EDGE_GAP = 400  # cycles between injected edges (25 us: 40,000 edges/s, far above a real wheel)
REPORT_SHIFT = 2  # x4 edges reported as 360 counts/rev (FD_ENC_REPORT_SHIFT)
IGNORED = {"HELLO", "STATUS"}  # name the build (flags, reset cause, simulator bit)
TIMING = {"exec_us", "exec_max_us"}  # measured on the AVR, passed as 0 to the host core

E = DEFAULT.enums
PARAM = {p.name: p.id for p in DEFAULT.schema.params}


def start(kind: str, **f: int) -> tuple[str, dict[str, int]]:
    fields = dict(
        kind=int(E["TrajectoryKind"][kind.upper()]),
        speed_mm_s=200,
        radius_mm=500,
        length_mm=0,
        direction=1,
        laps=0,
        duration_ms=0,
        offset_x_mm=0,
        offset_y_mm=0,
        offset_heading_mrad=0,
    )
    fields.update(f)
    return "START_TRAJECTORY", fields


def pset(name: str, value: int) -> tuple[str, dict[str, int]]:
    return "PARAM_SET", {"id": PARAM[name], "value": value}


def mode(controller: str, inner: str = "PI") -> tuple[str, dict[str, int]]:
    return "SET_MODE", {
        "controller": int(E["ControllerMode"][controller.upper()]),
        "inner": int(E["InnerLoopMode"][inner.upper()]),
    }


# tick -> commands sent after that tick's step (they arrive before the next one)
SCENARIO: dict[int, list[tuple[str, dict[str, int]]]] = {
    # This host sends only at the scenario's ticks (up to 1.7 s apart): the host timeout off, on
    # purpose; the diagnostic frame every tick (then every 7 from tick 400), so both frames of
    # every tick are compared.
    2: [pset("host_timeout", 0), pset("diag_divider", 1)],
    3: [("ARM", {})],
    4: [start("circle", offset_y_mm=-220)],  # the paper's 0.22 m start offset, hybrid
    90: [mode("pid")],
    140: [mode("flc")],
    190: [mode("hybrid", "motor_flc")],
    240: [pset("kp_base", 3500), pset("d_filter_n", 20000)],
    260: [start("eight", radius_mm=400, speed_mm_s=300, direction=-1, offset_heading_mrad=400)],
    330: [mode("hybrid", "pi"), pset("wheel_kp", 900)],
    360: [start("line", length_mm=600, speed_mm_s=-250, offset_y_mm=150)],
    400: [pset("diag_divider", 7)],
    # a lower duty limit for the twists: the wheel loop saturates (and the flags say so)
    430: [pset("pwm_limit", 160), ("TWIST", {"v_mm_s": 150, "omega_mrad_s": -900})],
    440: [("TWIST", {"v_mm_s": -300, "omega_mrad_s": 2500})],
    450: [pset("kp_base", 999_999_999), ("PARAM_GET", {"id": PARAM["kp_base"]})],  # NACK
    500: [("ESTOP", {})],
    505: [("STATUS_REQUEST", {}), ("CLEAR_FAULT", {}), ("ARM", {})],
    508: [start("circle", radius_mm=250, speed_mm_s=400, direction=-1, offset_x_mm=-100)],
}
TICKS = 560


@dataclass
class Wheel:
    pins: tuple[str, str]
    phase: int = 0
    edges: int = 0  # net x4 edges, as the firmware counts them
    v: float = 0.0  # edges per tick
    carry: float = 0.0


def drive(sim: SimAVR, wheel: Wheel, n: int) -> None:
    step = 1 if n > 0 else -1
    for _ in range(abs(n)):
        old = PHASES[wheel.phase]
        wheel.phase = (wheel.phase + step) % 4
        new = PHASES[wheel.phase]
        ch = 0 if old[0] != new[0] else 1  # one channel changes per edge (Gray code)
        sim.pin_set(wheel.pins[ch], new[ch])
        sim.run(EDGE_GAP)
        wheel.edges += step


def run_to_step_end(sim: SimAVR) -> None:
    """Run until the next step has ended (D13 falls)."""
    while True:
        sim.run(2000)
        edges = sim.edges()
        if edges and edges[-1][1] == 0:
            assert len(edges) <= 2, "more than one step ran"
            return


def comparable(msgs: list[Message]) -> list[tuple[str, dict[str, object]]]:
    return [
        (m.name, {k: v for k, v in m.fields.items() if k not in TIMING})
        for m in msgs
        if m.name not in IGNORED
    ]


def test_avr_and_host_core_send_identical_messages(sim: SimAVR) -> None:
    rng = random.Random(4)
    host = Core(simulator=False)
    sim.watch_pin("B5")
    wheels = [Wheel(PINS[0]), Wheel(PINS[1])]
    for w in wheels:
        for pin in w.pins:
            sim.pin_set(pin, 0)
    avr_dec, host_dec = DEFAULT.decoder(), DEFAULT.decoder()
    avr_msgs: list[Message] = []
    host_msgs: list[Message] = []
    seq = 0
    pwm = (0, 0)
    for tick in range(TICKS):
        run_to_step_end(sim)  # the AVR's step `tick` has run, with the counts injected before it
        pwm = host.step(*(w.edges >> REPORT_SHIFT for w in wheels))
        host_msgs += host_dec.feed(host.take_tx())
        avr_msgs += avr_dec.feed(sim.uart_read())
        # A first-order wheel (tau ~ 4 ticks) on the commanded PWM, a dead band, a disturbance.
        for i, w in enumerate(wheels):
            target = 0.0 if abs(pwm[i]) < 15 else pwm[i] * 0.32
            w.v += 0.25 * (target - w.v) + rng.gauss(0.0, 1.5)
            w.carry += w.v
            n = int(w.carry)
            w.carry -= n
            drive(sim, w, n)
        # The loop must be idle between steps: a step that began during the injection would
        # read part of it (the test would be void), and means something blocked the loop.
        assert not sim.edges(), f"tick {tick + 1} began while its encoder input was injected"
        for name, fields in SCENARIO.get(tick, []):
            frame = DEFAULT.encode_frame(name, seq, **fields)
            seq = (seq + 1) & 0xFF
            sim.uart_write(frame)
            host.feed(frame)
            host_msgs += host_dec.feed(host.take_tx())  # drained as the UART would
    # The UART finishes sending (simavr's takes ~3,000 cycles a byte), before the next step.
    for _ in range(60):
        sim.run(5000)
        avr_msgs += avr_dec.feed(sim.uart_read())
        late = sim.edges()
        assert not late, "the next step began before the UART had sent the last telemetry"
        if len(avr_msgs) >= len(host_msgs):
            break

    a, h = comparable(avr_msgs), comparable(host_msgs)
    tlm = [f for n, f in h if n == "TELEMETRY"]
    diag = [f for n, f in h if n == "TELEMETRY_DIAG"]
    # The scenario did what it says (otherwise the comparison proves little).
    assert len(tlm) >= TICKS - 5 and len(diag) >= 400
    assert {f["controller"] for f in diag} >= {0, 1, 2} and {f["inner"] for f in diag} == {0, 1}
    assert max(abs(f["e_y_mm"]) for f in tlm) >= 150
    assert len({f["dkp_milli"] for f in tlm}) > 50  # the gain table off its nodes
    assert any(f["flags"] & 3 for f in diag)  # PWM saturation seen
    names = [n for n, _ in h]
    assert "NACK" in names and "PARAM_VALUE" in names and names.count("ACK") >= 15
    for i, (x, y) in enumerate(zip(a, h, strict=False)):
        assert x == y, f"message {i} differs (AVR vs host):\n{x}\n{y}"
    assert len(a) == len(h), f"AVR sent {len(a)} messages, the host core {len(h)}"
