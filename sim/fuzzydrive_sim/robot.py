"""The simulated robot: the plant plus the firmware's own C++ core (``fuzzydrive.native``).

One :meth:`SimRobot.tick` is one 50 Hz control period, in the order of the Uno firmware's loop:

1. the bytes the host sent during the previous period are fed to the core (at most one
   period's worth at the link's baud rate, the rest waits, as in a UART);
2. the encoders are sampled (time ``t = ticks x 20 ms``) and handed to the core's step;
3. the core's TX bytes of the tick are taken (at most ``baud/10/50`` bytes per tick when the
   core allows a cap; its TX ring drops and counts what does not fit, as on the robot), followed
   by a simulator-only SIM_GROUND_TRUTH frame with the true pose at the same instant. The
   period's UART bytes that the telemetry leaves unused drain the ring while the next tick's
   step 1 feeds the host's bytes in pieces (`RX_SLOTS`), so replies to a burst of requests go
   out as the firmware's main loop sends them, not all at once into the ring;
4. the motor commands are applied to the plant for the next 20 ms.

The core boots disarmed and sends HELLO at construction (read it with :meth:`take_boot`, or it
precedes the first tick's bytes). The controller is never re-implemented in Python.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fuzzydrive.client.params import lookup
from fuzzydrive.native import Core
from fuzzydrive.protocol import DEFAULT
from fuzzydrive_sim.camera import Camera, PoseFeedback
from fuzzydrive_sim.plant import PRESETS, Plant, RobotParams, apply_disturbance
from fuzzydrive_sim.robotfile import RobotFileError, load_robot, parse_override, validate

#: Pieces in which a tick feeds the host's bytes of the last period, each followed by its share
#: of the UART's time (see `SimRobot.tick`).
RX_SLOTS = 8
#: Protocol id of the simulator-only ground-truth message (messages.toml, 0xE0-0xFE range).
GROUND_TRUTH_MESSAGE = "SIM_GROUND_TRUTH"


class Controller(Protocol):
    """What the simulator needs from a control core (``fuzzydrive.native.Core`` fits)."""

    def step(self, enc_left: int, enc_right: int, prev_exec_us: int = 0) -> tuple[int, int]:
        """One tick from cumulative encoder counts; returns PWM duties [duty/255]."""
        ...

    def feed(self, data: bytes) -> None:
        """Bytes received from the host."""
        ...

    def take_tx(self) -> bytes:
        """Bytes the core queued for transmission."""
        ...


class Robot(Protocol):
    """What the pty server and the pyserial handlers serve: `SimRobot` (SIL) or
    `fuzzydrive_sim.pil.PilRobot` (the firmware ELF in simavr), one 50 Hz tick at a time."""

    params: RobotParams
    seed: int
    period_ms: int
    ticks: int

    @property
    def t_s(self) -> float:
        """Simulated time [s]."""
        ...

    def take_boot(self) -> bytes:
        """The boot bytes (HELLO), once."""
        ...

    def receive(self, data: bytes) -> None:
        """Bytes from the host, delivered before the next tick's step."""
        ...

    def request_hello(self) -> None:
        """Queue a HELLO_REQUEST as a host would."""
        ...

    def tick(self) -> bytes:
        """Run one tick; the bytes the robot sent."""
        ...


def firmware_geometry(params: RobotParams) -> dict[str, int]:
    """The firmware parameters that describe the robot's nominal geometry (wire units).

    ``wheel_diameter`` and ``wheelbase`` [µm] and ``encoder_cpr`` [count/rev]: what the owner
    of a robot configures once so that its odometry matches its wheels and encoders.
    """
    w, e = params.wheels, params.encoder
    return {
        "wheel_diameter": round(w.diameter_mm * 1000.0),
        "wheelbase": round(w.wheelbase_mm * 1000.0),
        "encoder_cpr": e.counts_per_rev,
    }


def make_core() -> Controller:
    """A fresh firmware core built for the host (flags: simulator) with its own, erased EEPROM
    (each simulated robot boots on its defaults, whatever another robot saved)."""
    core: Controller = Core(simulator=True)
    return core


def make_configured_core(params: RobotParams) -> Controller:
    """A core for ``params``: when its geometry is not the firmware's default, it boots with
    that geometry stored in its EEPROM.

    A robot whose nominal geometry (`firmware_geometry`) differs from the defaults has it saved
    (PARAM_SAVE, by a first core on the robot's EEPROM) before its core boots, so a PARAM_LOAD
    restores it; the firmware defaults would otherwise scale its odometry by the ratio of the
    diameters. The paper's robot: `make_core`.
    """
    geo = {k: v for k, v in firmware_geometry(params).items() if v != lookup(k).default}
    if not geo:
        return make_core()
    setup = Core(simulator=True)
    for name, value in geo.items():
        if setup.param_set(lookup(name).id, value) != 0:
            raise RobotFileError(f"the firmware refuses {name} = {value}")
    setup.take_tx()
    setup.feed(DEFAULT.encode_frame("PARAM_SAVE", 0))
    setup.step(0, 0)
    acks = [m.name for m in DEFAULT.decoder().feed(setup.take_tx())]
    if "ACK" not in acks:
        raise RuntimeError(f"the simulated EEPROM did not take the geometry: {acks}")
    core: Controller = Core(simulator=True, eeprom=setup.eeprom)
    return core


def hello_request_frame() -> bytes:
    """Wire bytes of a HELLO_REQUEST (frozen seed: valid for any schema)."""

    return DEFAULT.encode_frame("HELLO_REQUEST", 0)


class HostSide:
    """The host's side of a simulated robot, shared by `SimRobot` and the PIL robot: its clock,
    the boot bytes and the bytes in. A subclass sets ``ticks``, ``period_ms``, ``_boot`` (what
    the firmware sent at boot), ``_rx`` (host bytes for the next tick) and, with ground truth
    on, ``_gt_encode`` (`_ground_truth_encoder`) and ``_gt_seq``."""

    ticks: int
    period_ms: int
    seed: int
    _boot: bytes
    _rx: bytearray
    #: The overhead camera sending POSE_FIX frames (`attach_camera`), or None.
    camera: Camera | None = None
    _gt_encode: Callable[[int, int, int, int, int], bytes] | None = None
    _gt_seq: int = 0

    def _ground_truth_frame(self, t_ms: int, pose: tuple[float, float, float]) -> bytes:
        """SIM_GROUND_TRUTH of the true pose (m, m, rad) at ``t_ms``, with the next sequence
        number (the simulator-only frames have their own)."""
        assert self._gt_encode is not None
        x, y, th = pose
        frame = self._gt_encode(
            self._gt_seq,
            t_ms & 0xFFFFFFFF,
            _sat32(round(x * 1e6)),
            _sat32(round(y * 1e6)),
            max(-3141593, min(3141593, round(th * 1e6))),
        )
        self._gt_seq = (self._gt_seq + 1) & 0xFF
        return frame

    def attach_camera(self, feedback: PoseFeedback | None) -> None:
        """Give the robot an overhead camera (`fuzzydrive_sim.camera`; None: none)."""
        self.camera = None if feedback is None else Camera(feedback, self.seed, self.period_ms)

    def _camera_in(self, t_s: float) -> None:
        """The camera's frames that have arrived by ``t_s`` join the host's bytes."""
        if self.camera is not None:
            self._rx += self.camera.arrived(t_s)

    def _camera_capture(self, t_s: float, pose: tuple[float, float, float]) -> None:
        if self.camera is not None:
            self.camera.capture(t_s, pose)

    @property
    def t_s(self) -> float:
        """Simulated time [s] (ticks run x period)."""
        return self.ticks * self.period_ms / 1000.0

    def take_boot(self) -> bytes:
        """The bytes the firmware sent at boot (HELLO), once; empty afterwards (and once a
        tick has sent them)."""
        out, self._boot = self._boot, b""
        return out

    def receive(self, data: bytes) -> None:
        """Bytes from the host; they enter the firmware at the start of the next tick."""
        self._rx += data

    def request_hello(self) -> None:
        """Ask the firmware for a HELLO as a host would (used on a new connection)."""
        self._rx += hello_request_frame()


class SimRobot(HostSide):
    """A simulated robot: plant + firmware core, advanced tick by tick.

    Parameters
    ----------
    params : RobotParams, optional
        The robot (default: the default robot file).
    seed : int
        Seed of the plant's random generator (numpy PCG64): same seed, same bytes.
    disturbance : str, optional
        Disturbance preset applied over ``params`` (``nominal``, ``slip``, ``odobias``, ``all``).
    core_factory : callable, optional
        Builds the controller (default: the firmware core, :func:`make_core`).

    Attributes
    ----------
    plant : Plant
        The physics (true pose, wheel speeds, encoder state).
    core : Controller
        The firmware core.
    ticks : int
        Control ticks run.
    """

    def __init__(
        self,
        params: RobotParams | None = None,
        seed: int = 0,
        disturbance: str | None = None,
        core_factory: Callable[[], Controller] | None = None,
    ) -> None:
        base = params if params is not None else load_robot()
        self.params = apply_disturbance(base, disturbance)
        self.seed = seed
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.plant = Plant(self.params, self.rng)
        self.core = (
            core_factory() if core_factory is not None else make_configured_core(self.params)
        )
        sp = self.params.sim
        self.period_ms = 1000 // sp.loop_hz
        self.tick_budget = sp.baud // 10 // sp.loop_hz if sp.baud > 0 else 0
        self._capped = self._core_takes_cap()
        self._rx = bytearray()
        self._uart_left = 0  # UART bytes of the last period not used by its telemetry
        self.ticks = 0
        self.last_pwm = (0, 0)
        self._gt_seq = 0
        self._gt_encode = None
        if sp.ground_truth:
            self._gt_encode = _ground_truth_encoder()
        self._boot = self._take_tx()

    def _drain_while_receiving(self, chunk: bytes) -> bytes:
        """The rest of the last period on the UART: the host's bytes of that period arrive and
        are answered while the TX ring drains what the period's telemetry left of its budget.

        Fed in `RX_SLOTS` pieces, each followed by its share of the UART's bytes, as the
        firmware's main loop answers commands while the UART sends: a burst of requests fills
        the 128-B ring only as fast as replies outgrow the line, as on the robot.
        """
        if not chunk:  # nothing to answer: the ring is empty (the last take left budget over)
            return b""
        left = self._uart_left
        out = b""
        n = min(RX_SLOTS, len(chunk))
        for i in range(n):
            self.core.feed(chunk[len(chunk) * i // n : len(chunk) * (i + 1) // n])
            share = left * (i + 1) // n - left * i // n
            if share:
                out += self._take_tx(share)
        return out

    def _core_takes_cap(self) -> bool:
        try:
            sig = inspect.signature(self.core.take_tx)
        except (TypeError, ValueError):
            return False
        return "max_bytes" in sig.parameters

    def _take_tx(self, max_bytes: int | None = None) -> bytes:
        if self._capped and self.tick_budget:
            take: Callable[..., bytes] = self.core.take_tx
            return take(max_bytes=self.tick_budget if max_bytes is None else max_bytes)
        return self.core.take_tx()

    def tick(self) -> bytes:
        """Run one control tick; return the bytes the robot sent during it."""
        self._camera_in(self.ticks * self.period_ms / 1000.0)
        out = self._boot
        self._boot = b""
        chunk = b""
        if self._rx:
            if self.tick_budget and len(self._rx) > self.tick_budget:
                chunk = bytes(self._rx[: self.tick_budget])
                del self._rx[: self.tick_budget]
            else:
                chunk = bytes(self._rx)
                self._rx.clear()
        if self._capped and self.tick_budget:
            out += self._drain_while_receiving(chunk)
        elif chunk:
            self.core.feed(chunk)
        plant = self.plant
        enc_l, enc_r = plant.encoder_counts()
        t_ms = self.ticks * self.period_ms
        pwm = self.core.step(enc_l, enc_r, 0)
        self._camera_capture(t_ms / 1000.0, plant.pose())
        sent = self._take_tx()
        self._uart_left = max(0, self.tick_budget - len(sent))
        out += sent
        if self._gt_encode is not None:
            out += self._ground_truth_frame(t_ms, plant.pose())
        plant.advance(pwm[0], pwm[1])
        self.last_pwm = pwm
        self.ticks += 1
        return out

    def run(self, seconds: float) -> bytes:
        """Run ticks for ``seconds`` of simulated time [s]; return all bytes sent."""
        n = math.ceil(seconds * 1000.0 / self.period_ms - 1e-9)
        return b"".join(self.tick() for _ in range(n))


@dataclass(frozen=True)
class TractionLimits:
    """The common smoothness limits the tyres allow (`traction_limits`).

    Attributes
    ----------
    accel_max_m_s2 : float
        Linear acceleration limit [m/s^2] (the firmware's ``accel_max``).
    alpha_max_rad_s2 : float
        Angular acceleration limit [rad/s^2] (the firmware's ``omega_rate_max``).
    """

    accel_max_m_s2: float
    alpha_max_rad_s2: float

    def params(self) -> dict[str, int]:
        """The two limits as firmware parameters in wire units (mm/s^2, mrad/s^2)."""
        return {
            "accel_max": round(self.accel_max_m_s2 * 1000.0),
            "omega_rate_max": round(self.alpha_max_rad_s2 * 1000.0),
        }


def traction_limits(robot: str | None) -> TractionLimits:
    """Acceleration limits under which a robot file's drive wheels do not slip.

    Each drive wheel transmits at most ``F = mu N``, ``N = f m g / 2`` (``f`` the fraction of
    the weight on the drive wheels). Half of that budget goes to each kind of acceleration, so
    that both limits used at once still grip on a straight path (a curve's centripetal
    acceleration takes its share of the rest; beyond the circle the plant slips):

    * linear: ``m a / 2 <= F / 2``, ``a_max = mu f g / 2``;
    * angular (the wheels push in opposite directions): ``I alpha / b <= F / 2``,
      ``alpha_max = mu f m g b / (4 I)``.

    The paper's robot (mu 0.6, 1.5 kg, f 0.8, I 0.017 kg m^2, b 0.25 m): 2.35 m/s^2 and
    26.0 rad/s^2.

    Parameters
    ----------
    robot : str or None
        Robot file (None: the default robot).

    Raises
    ------
    RobotFileError
        Bad robot file.
    """
    p = load_robot(robot)
    t = p.traction
    force = t.wheel_force_max_n
    b_m = p.wheels.wheelbase_mm / 1000.0
    return TractionLimits(
        accel_max_m_s2=0.5 * force / (0.5 * t.mass_kg),
        alpha_max_rad_s2=0.5 * force * b_m / t.yaw_inertia_kg_m2,
    )


def robot_params(
    robot: str | None, disturbance: str | None, seed: int, overrides: Sequence[str]
) -> RobotParams:
    """The plant's parameters from the user-facing options: file, preset, then overrides.

    ``seed`` is only checked here (each simulator seeds its own noise).

    Raises
    ------
    RobotFileError
        Bad robot file, override, preset name or seed (the message names the culprit).
    """
    if seed < 0:
        raise RobotFileError(f"seed = {seed}: must be >= 0")
    if disturbance is not None and disturbance not in PRESETS:
        raise RobotFileError(f"unknown disturbance {disturbance!r}; known: {', '.join(PRESETS)}")
    params = apply_disturbance(load_robot(robot), disturbance)
    if overrides:
        data: dict[str, dict[str, object]] = {}
        for text in overrides:
            section, key, value = parse_override(text)
            data.setdefault(section, {})[key] = value
        params = validate(data, base=params)
    return params


def build_robot(
    robot: str | None = None,
    disturbance: str | None = None,
    seed: int = 0,
    overrides: tuple[str, ...] | list[str] = (),
    core_factory: Callable[[], Controller] | None = None,
    *,
    pose_feedback: PoseFeedback | None = None,
) -> SimRobot:
    """A simulated robot from the user-facing options (CLI and ``sim://`` URL).

    Parameters
    ----------
    robot : str, optional
        Robot file path (default: ``sim/robots/default.toml``).
    disturbance : str, optional
        Disturbance preset (``nominal``, ``slip``, ``odobias``, ``all``); None = the file's.
    seed : int
        Random seed (>= 0).
    overrides : sequence of str
        ``section.key=value`` overrides applied after the preset, validated like the file.
    pose_feedback : PoseFeedback, optional
        An overhead camera sending POSE_FIX frames (`fuzzydrive_sim.camera`).

    Raises
    ------
    RobotFileError
        Bad robot file, override, preset name or seed (the message names the culprit).
    """
    params = robot_params(robot, disturbance, seed, overrides)
    r = SimRobot(params, seed=seed, core_factory=core_factory)
    r.attach_camera(pose_feedback)
    return r


def _ground_truth_encoder() -> Callable[[int, int, int, int, int], bytes]:
    """The SIM_GROUND_TRUTH frame encoder: ``encode(seq, t_ms, x_um, y_um, theta_urad)``.

    The codec's precompiled layout for the message (`Codec.packer`), its fields put in the
    definition's order once; the values are the plant's, saturated to their ranges by `tick`.
    """
    names = ("t_ms", "x_um", "y_um", "theta_urad")
    mdef = DEFAULT.message_def(GROUND_TRUTH_MESSAGE)
    order = [names.index(f.name) for f in mdef.fields]  # ValueError: the definition changed
    pack = DEFAULT.packer(GROUND_TRUTH_MESSAGE)
    if order == list(range(len(names))):
        return pack

    def encode(seq: int, *values: int) -> bytes:
        return pack(seq, *(values[k] for k in order))

    return encode


def _sat32(v: int) -> int:
    return max(-(2**31), min(2**31 - 1, v))
