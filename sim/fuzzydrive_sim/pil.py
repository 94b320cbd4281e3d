"""Processor in the loop: the firmware ELF in simavr drives the simulator's plant.

`PilRobot` has the interface of `fuzzydrive_sim.robot.SimRobot` (``tick``, ``receive``,
``request_hello``, ``take_boot``, ``t_s``...), so the pty server and the pyserial handler serve
either. The plant is the same `fuzzydrive_sim.plant.Plant` with the same random draws; only the
controller differs: the real AVR build, read and driven through its pins.

Sampling convention (one control tick ``k``, tick instant ``t_k`` = Timer1 compare match):

1. Host bytes received since the previous tick enter the simulated UART at once; at the
   link's baud rate they arrive, and the firmware's main loop handles them, before ``t_k``
   (at most the bytes that fit before ``t_k - GUARD``; the rest waits for the next tick).
2. The firmware's step ``k`` reads the encoders at ``t_k`` (plus its interrupt latency) and
   writes the PWM (D11, the latency pin, goes high then low).
3. At ``t_k + READ_DELAY`` (2 ms: after the step's PWM write and after any direct reversal the
   Timer0 overflow completes) the plant reads the driver's inputs: the PWM compare registers,
   their compare-output mode and the direction (and enable) pins of the firmware's driver.
4. The plant advances one tick (20 ms) with those duties, exactly as the SIL's plant does with
   the core's output; the ground truth of ``t_k`` is published (SIM_GROUND_TRUTH after step
   ``k``'s TELEMETRY).
5. The tick's encoder motion is played on the real pins as quadrature edges, at the plant's
   edge times (wheel angle crossings, linear within a physics substep) mapped affinely from
   ``[t_k, t_k+1)`` onto ``[t_k + READ_DELAY, t_k+1 - GUARD]``, at least ``MIN_GAP`` cycles
   apart per wheel. The firmware's read at ``t_k+1`` therefore sees exactly the plant's count
   at the end of the tick, the count the SIL hands its core.

So both engines apply the duty of step ``k`` over the same 20 ms of plant time and read the
same counts: their TELEMETRY is identical but for the measured execution times.
"""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path

import numpy as np

from fuzzydrive.client.params import lookup
from fuzzydrive.native import Core
from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive.protocol.codec import cobs_decode
from fuzzydrive_sim.camera import PoseFeedback
from fuzzydrive_sim.plant import Plant, RobotParams, apply_disturbance
from fuzzydrive_sim.robot import (
    HostSide,
    _ground_truth_encoder,
    firmware_geometry,
    make_configured_core,
    robot_params,
)
from fuzzydrive_sim.robotfile import RobotFileError, load_robot
from fuzzydrive_sim.simavr import SimAVR, SimAVRError

__all__ = ["DEFAULT_ELF", "PilRobot", "build_pil_robot", "motor_inputs"]

DEFAULT_ELF = "build/firmware/firmware.elf"

#: Encoder pins (AVR names) of the Uno firmware (firmware/uno/pins.h): (A, B) left, right.
ENCODER_PINS = (("D2", "D4"), ("D3", "D7"))
#: The latency pin (D11 = PB3): high from the step's encoder read until both PWMs are written.
LATENCY_PIN = "B3"
READ_DELAY_S = 0.002
GUARD_S = 0.0002
#: Minimum spacing of one wheel's edges [cycles] (50 us): longer than the encoder ISRs (about
#: 210 cycles) plus the other interrupts, so the decoder never sees two changes at once.
MIN_GAP = 800
#: Boot: the firmware must have sent its HELLO within this time [s] (before its first step).
BOOT_S = 0.018

_SIMULATOR_FLAG = 2  # HelloFlags.simulator
_BUILD_L298N, _BUILD_TB6612, _BUILD_DRV8833 = 1, 2, 4


def motor_inputs(sim: SimAVR, wiring: str) -> tuple[int, int]:
    """Signed duties (left, right) [duty/255] the driver's inputs command now.

    ``wiring`` is the firmware's driver (``l298n``, ``tb6612``, ``drv8833``): Timer0's compare
    registers OCR0A (left, D6) and OCR0B (right, D5), their compare-output mode in TCCR0A, the
    direction pins D8/D9 (left) and D10/D12 (right) and, for the TB6612/DRV8833, the enable pin
    A0. A disconnected compare output (pin low) or a coasting or braking bridge is 0.
    """
    tccr = sim.read("TCCR0A")
    portb = sim.read("PORTB")
    ocr = (sim.read("OCR0A"), sim.read("OCR0B"))
    com = ((tccr >> 6) & 3, (tccr >> 4) & 3)  # COM0A1:0, COM0B1:0
    dirs = (((portb >> 0) & 1, (portb >> 1) & 1), ((portb >> 2) & 1, (portb >> 4) & 1))
    if wiring != "l298n" and not sim.read("PORTC") & 1:
        return 0, 0  # STBY / nSLEEP low
    out = []
    for i in range(2):
        if not com[i] & 2:
            out.append(0)  # disconnected: the PWM pin is held low
            continue
        if wiring == "drv8833":  # IN2 = direction level, IN1 PWM (inverted in reverse)
            rev = dirs[i][0]
            if (com[i] == 3) != bool(rev):
                out.append(0)  # inconsistent mode: brake or coast
            else:
                out.append(-ocr[i] if rev else ocr[i])
            continue
        in1, in2 = dirs[i]
        out.append(ocr[i] if (in1, in2) == (1, 0) else -ocr[i] if (in1, in2) == (0, 1) else 0)
    return out[0], out[1]


def _cobs_id(frame: bytes) -> int:
    """The message id (first decoded byte) of a COBS frame without its delimiter."""
    return 0 if not frame or frame[0] == 1 else frame[1]


class PilRobot(HostSide):
    """The firmware ELF in simavr around the simulator's plant, advanced tick by tick.

    Parameters
    ----------
    params : RobotParams, optional
        The robot (default: the default robot file).
    seed : int
        Seed of the plant's random generator (the same draws as the SIL's robot).
    disturbance : str, optional
        Disturbance preset applied over ``params``.
    elf : str or Path
        Firmware ELF (``make firmware-elf``).

    Raises
    ------
    RobotFileError
        A robot the firmware cannot be (a driver other than the firmware's, an encoder
        decoding other than x1, a geometry the firmware refuses).
    SimAVRError
        The ELF does not load or sends no HELLO.
    """

    def __init__(
        self,
        params: RobotParams | None = None,
        seed: int = 0,
        disturbance: str | None = None,
        elf: str | Path = DEFAULT_ELF,
    ) -> None:
        base = params if params is not None else load_robot()
        self.params = apply_disturbance(base, disturbance)
        p = self.params
        # A geometry other than the firmware defaults is stored in the MCU's EEPROM before it
        # boots: the same parameter block the SIL's robot boots with (make_configured_core).
        geo = {k: v for k, v in firmware_geometry(p).items() if v != lookup(k).default}
        eeprom: bytes | None = None
        if geo:
            setup = make_configured_core(p)
            assert isinstance(setup, Core)  # the host build, with its own EEPROM image
            eeprom = setup.eeprom.read()
        if p.encoder.decoding != 1:
            raise RobotFileError(
                f"simavr: encoder.decoding = {p.encoder.decoding}: the firmware reports x1 "
                "counts (FD_ENC_REPORT_SHIFT 2)"
            )
        self.seed = seed
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.plant = Plant(p, self.rng)
        self.plant.record_substeps = True
        sp = p.sim
        self.period_ms = 1000 // sp.loop_hz
        self.sim = SimAVR(elf)
        if eeprom is not None:
            self.sim.eeprom_write(0, eeprom)
        self.elf = Path(elf)
        f = self.sim.frequency_hz
        self._cpt = f * self.period_ms // 1000  # cycles per tick
        self._read_delay = round(READ_DELAY_S * f)
        self._guard = round(GUARD_S * f)
        self._codec = DEFAULT
        self._hello_id = DEFAULT.message_def("HELLO").id
        self._tlm_id = DEFAULT.message_def("TELEMETRY").id
        self._gt_encode = None
        if sp.ground_truth:
            self._gt_encode = _ground_truth_encoder()
        self._gt_seq = 0
        self._gt: deque[tuple[int, bytes]] = deque()  # (t_ms, frame) waiting for its TELEMETRY
        self._pend = bytearray()  # firmware output after the last frame delimiter
        self._rx = bytearray()
        self.ticks = 0
        self.last_pwm = (0, 0)
        self.wiring = "l298n"
        self._t0 = 0  # cycle of tick 0 (set at boot)
        self._hello: Message | None = None  # the firmware's last HELLO
        for i, (a, b) in enumerate(ENCODER_PINS):
            self.sim.quad_config(i, a, b)
            self.sim.quad_set_phase(i, 2)  # both high, at cycle 0 (see SimAVR.quad_set_phase)
        self.sim.watch_pin(LATENCY_PIN)
        self._boot = self._boot_firmware(p)

    # ---- boot ----
    def _boot_firmware(self, p: RobotParams) -> bytes:
        sim = self.sim
        limit = round(BOOT_S * sim.frequency_hz)
        # the encoder interrupts on (encoder_init): from here the firmware counts every edge
        while not (sim.read("EIMSK") & 3 == 3 and sim.read("PCICR") & 4):
            if sim.cycle > limit:
                raise SimAVRError(f"{self.elf}: the firmware did not set up its encoders")
            sim.run(50)
        # Timer1 starts (tick_init, right after): its first compare match, tick 0, comes one
        # period later; every tick instant follows from it whatever delays a step
        while not sim.read("TIMSK1") & 2:  # OCIE1A
            if sim.cycle > limit:
                raise SimAVRError(f"{self.elf}: the firmware did not start its tick timer")
            sim.run(50)
        self._t0 = sim.cycle + self._cpt
        # E(0) edges (0..3, the encoders' initial phase): the count stays 0, the phase is right
        for side in range(2):
            e0 = int(self.plant.quadrature_edges(np.zeros(1), side)[0])
            start = sim.cycle + 100
            sim.quad_schedule(side, [start + MIN_GAP * j for j in range(e0)], [1] * e0)
        out = b""
        while self._hello is None and sim.cycle < limit:
            sim.run(1000)
            out += self._frames(sim.uart_read())
        if self._hello is None:
            raise SimAVRError(f"{self.elf}: no HELLO within {BOOT_S * 1000:.0f} ms of reset")
        flags = int(self._hello["build_flags"])
        self.wiring = (
            "drv8833" if flags & _BUILD_DRV8833 else "tb6612" if flags & _BUILD_TB6612 else "l298n"
        )
        if p.driver.type not in ("ideal", self.wiring):
            raise RobotFileError(
                f"simavr: driver.type = {p.driver.type} but the ELF drives a {self.wiring}"
            )
        cpb = (8 if sim.read("UCSR0A") & 2 else 16) * (sim.read("UBRR0L") + 1) * 10
        self._cycles_per_byte = cpb
        return out

    # ---- the firmware's output ----
    def _frames(self, data: bytes) -> bytes:
        """Pass the firmware's bytes on by whole frames: HELLO marked as a simulator's (so a
        host expects ground truth), each SIM_GROUND_TRUTH after its tick's TELEMETRY."""
        self._pend += data
        end = self._pend.rfind(0)
        if end < 0:
            return b""
        chunk = bytes(self._pend[: end + 1])
        del self._pend[: end + 1]
        out = bytearray()
        for frame in chunk.split(b"\x00")[:-1]:
            if not frame:
                out += b"\x00"  # an idle delimiter (the firmware sends one at boot)
                continue
            mid = _cobs_id(frame)
            if mid == self._hello_id:
                msgs = self._codec.decode_frames(frame + b"\x00")
                if msgs and msgs[0].name == "HELLO":
                    h = msgs[0]
                    h.fields["flags"] = int(h.fields["flags"]) | _SIMULATOR_FLAG
                    self._hello = h
                    out += self._codec.encode(h)
                    continue
            out += frame + b"\x00"
            if mid == self._tlm_id and self._gt:
                t = int.from_bytes(cobs_decode(frame)[2:6], "little")
                while self._gt and self._gt[0][0] <= t:
                    out += self._gt.popleft()[1]
        return bytes(out)

    # ---- SimRobot interface ----
    def _tick_at(self, k: int) -> int:
        """Cycle of tick ``k``: Timer1's compare match (within 50 cycles)."""
        return self._t0 + k * self._cpt

    def tick(self) -> bytes:
        """Run one control tick; return the bytes the robot sent during it."""
        sim = self.sim
        k = self.ticks
        self._camera_in(k * self.period_ms / 1000.0)
        if self._rx:
            room = (self._tick_at(k) - self._guard - sim.cycle) // self._cycles_per_byte
            n = max(0, min(len(self._rx), room))
            if n:
                sim.uart_write(bytes(self._rx[:n]))
                del self._rx[:n]
        # step k: D11 rises at the encoder read and falls when both PWMs are written
        got: list[tuple[int, int]] = []
        while len(got) < 2:
            before = len(got)
            sim.run_until_edges(2 * self._cpt, 2 - len(got))
            got += sim.edges()
            if len(got) == before:
                raise SimAVRError(f"the firmware ran no step for {2 * self._cpt} cycles")
        t_k = self._tick_at(k)
        if got[0][0] < t_k:
            raise SimAVRError(f"step {k} began at cycle {got[0][0]}, before its tick {t_k}")
        if sim.cycle < t_k + self._read_delay:
            sim.run(t_k + self._read_delay - sim.cycle)
        while sim.read("TIMSK0") & 1:  # a direct reversal waits for the Timer0 overflow
            sim.run(256)
        pwm = motor_inputs(sim, self.wiring)
        plant = self.plant
        t_ms = k * self.period_ms
        self._camera_capture(t_ms / 1000.0, plant.pose())
        if self._gt_encode is not None:
            self._gt.append((t_ms, self._ground_truth_frame(t_ms, plant.pose())))
        phi0 = plant.phi.copy()
        plant.advance(pwm[0], pwm[1])
        start = sim.cycle + 16
        end = t_k + self._cpt - self._guard
        sub = plant.substep_phi
        assert sub is not None
        for side in range(2):
            cyc, steps = self._edges(side, float(phi0[side]), sub[side], start, end)
            if cyc:
                sim.quad_schedule(side, cyc, steps)
        self.last_pwm = pwm
        self.ticks += 1
        # the step's frames go out: run until the step is over (D13 low: its frames are
        # queued) and the UART is idle after a whole frame (UDRIE0 clear)
        out = bytearray(self._frames(sim.uart_read()))
        while sim.cycle < end and (
            self._pend or sim.read("UCSR0B") & 0x20 or sim.read("PORTB") & 0x20
        ):
            sim.run(4 * self._cycles_per_byte)
            out += self._frames(sim.uart_read())
        while len(self._gt) > 2:  # no TELEMETRY for them (telemetry off): publish anyway
            out += self._gt.popleft()[1]
        if self._boot:  # the boot HELLO goes with the first tick unless taken before (SIL)
            out[:0] = self._boot
            self._boot = b""
        return bytes(out)

    def _edges(
        self, side: int, phi0: float, sub: np.ndarray, start: int, end: int
    ) -> tuple[list[int], list[int]]:
        """Edge cycles and steps of wheel ``side`` for the tick just advanced (see module)."""
        plant = self.plant
        e = plant.p.encoder
        kk = 4.0 * e.ppr / (2.0 * math.pi)
        off = 4.0 * float(plant.enc_phase[side]) / e.decoding
        phis = phi0 + sub
        idx = plant.quadrature_edges(phis, side).tolist()
        e_start = int(plant.quadrature_edges(np.array([phi0]), side)[0])
        idx[-1] = int(plant.quadrature_edges(plant.phi[side : side + 1], side)[0])  # exact end
        if idx[-1] == e_start and all(i == e_start for i in idx):
            return [], []
        v = [phi0 * kk + off, *(phis * kk + off).tolist()]
        n = len(idx)
        span = end - start
        fr: list[float] = []
        steps: list[int] = []
        prev = e_start
        for j, cur in enumerate(idx):
            if cur == prev:
                continue
            a, b = v[j], v[j + 1]
            d = b - a
            if cur > prev:
                levels = range(prev + 1, cur + 1)
                st = 1
            else:
                levels = range(prev, cur, -1)
                st = -1
            for lev in levels:
                x = (lev - a) / d if d != 0 else 0.5
                fr.append((j + min(1.0, max(0.0, x))) / n)
                steps.append(st)
            prev = cur
        cyc = [start + round(f * span) for f in fr]
        for i in range(1, len(cyc)):
            cyc[i] = max(cyc[i], cyc[i - 1] + MIN_GAP)
        if cyc and cyc[-1] > end:
            cyc[-1] = end
            for i in range(len(cyc) - 2, -1, -1):
                cyc[i] = min(cyc[i], cyc[i + 1] - MIN_GAP)
            if cyc[0] < start:
                raise SimAVRError(
                    f"encoder {side}: {len(cyc)} edges in one tick do not fit, "
                    f"{MIN_GAP} cycles apart"
                )
        return cyc, steps

    def run(self, seconds: float) -> bytes:
        """Run ticks for ``seconds`` of simulated time [s]; return all bytes sent."""
        n = math.ceil(seconds * 1000.0 / self.period_ms - 1e-9)
        return b"".join(self.tick() for _ in range(n))

    def close(self) -> None:
        """Free the simulator."""
        self.sim.close()


def build_pil_robot(
    elf: str | Path = DEFAULT_ELF,
    robot: str | None = None,
    disturbance: str | None = None,
    seed: int = 0,
    overrides: tuple[str, ...] | list[str] = (),
    *,
    pose_feedback: PoseFeedback | None = None,
) -> PilRobot:
    """A PIL robot from the user-facing options (as `fuzzydrive_sim.robot.build_robot`).

    Raises
    ------
    RobotFileError
        Bad robot file, override, preset or seed, or a robot the firmware cannot be.
    SimAVRError
        The ELF or the harness library is missing or does not run.
    """
    params = robot_params(robot, disturbance, seed, overrides)
    r = PilRobot(params, seed=seed, elf=elf)
    r.attach_camera(pose_feedback)
    return r
