"""The robot side of the ground station: one thread owns the `Connection`.

The link thread reads the port continuously (every received message passes through
`Connection.on_message`, also while a command waits for its ACK, so the live stream never
stalls behind a command), runs the commands the web server queues (`Bridge.submit`, each
answered through a `concurrent.futures.Future`), keeps the parameter table, writes the CSV log
while recording, and reopens the port when it vanishes. The web server only reads what this
thread publishes (`frames`, `events`, `snapshot`).
"""

from __future__ import annotations

import _thread
import collections
import concurrent.futures
import contextlib
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fuzzydrive.client import (
    CommandRefused,
    Connection,
    LinkError,
    PortError,
    PortLost,
    Received,
)
from fuzzydrive.client.params import decimals, range_text, to_physical
from fuzzydrive.protocol import SCHEMA, Message, is_boot_hello
from fuzzydrive.protocol.schema import ParamDef
from fuzzydrive.protocol.trajectory import KINDS
from fuzzydrive.session import TrajectoryError, TrajectorySpec
from fuzzydrive.session.recorder import (
    KEEPALIVE_S,
    KeepAlive,
    Recorder,
    hello_text,
    is_simulator,
)
from fuzzydrive.ui import fields as table

#: Seconds between STATUS requests (the robot's link counters and parameter source).
STATUS_EVERY_S = 1.0

#: Frames kept for the web server between two of its reads (about 20 s at 50 Hz).
FRAME_BUFFER = 1000


class UiError(Exception):
    """A command the bridge could not do; the message is for the page."""


@dataclass
class Frame:
    """A streamed message as the page gets it: host wall-clock time [s], name, field values."""

    t: float
    name: str
    values: list[int]


def _enum_value(enum: str, text: object) -> int:
    e = SCHEMA.enums[enum]
    names = e.by_name()
    if isinstance(text, str) and text in names:
        return int(names[text])
    raise UiError(f"{text!r} is not one of {'|'.join(v.name for v in e.values)}")


def _number(args: dict[str, Any], key: str, default: float = 0.0) -> float:
    v = args.get(key, default)
    if v in ("", None):
        v = default
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise UiError(f"{key}: {v!r} is not a number") from None
    if not math.isfinite(x):
        raise UiError(f"{key}: {v!r} is not a finite number")
    return x


#: The page's entries: TrajectorySpec attribute -> entry (in the units of `USER_UNITS`).
TRAJ_ENTRIES = {
    "speed_m_s": "speed",
    "radius_m": "radius",
    "length_m": "length",
    "duration_s": "duration",
    "offset_x_m": "offset_x",
    "offset_y_m": "offset_y",
    "offset_heading_rad": "offset_heading",
}


def trajectory_fields(args: dict[str, Any]) -> dict[str, int]:
    """START_TRAJECTORY's wire fields from the page's form (SI units, heading in degrees).

    Raises
    ------
    UiError
        A value that is not a number or is out of the message's range (the range in SI units).
    """
    kind = str(args.get("kind", ""))
    if kind not in KINDS:
        raise UiError(f"trajectory {kind!r}: one of {', '.join(KINDS)}")
    speed = _number(args, "speed", 0.2)
    radius = _number(args, "radius", 0.5)
    length = _number(args, "length", 1.0)
    laps = _number(args, "laps", 1)
    duration = _number(args, "duration", 0)
    if speed <= 0:
        raise UiError("speed must be > 0 m/s")
    if kind in ("circle", "eight") and radius <= 0:
        raise UiError("radius must be > 0 m")
    if kind == "square" and length <= 0:
        raise UiError("a square needs its side length > 0 m")
    if laps < 0 or laps > 255 or laps != int(laps):
        raise UiError("laps must be a whole number 0..255")
    if kind in ("circle", "eight", "square") and laps == 0 and duration <= 0:
        raise UiError("laps 0 (unlimited) needs a duration")
    if kind == "line" and length <= 0 and duration <= 0:
        raise UiError("length 0 (unlimited) needs a duration")
    direction = str(args.get("direction", "ccw"))
    if direction not in ("ccw", "cw"):
        raise UiError("direction: ccw or cw")
    spec = TrajectorySpec(
        kind,
        speed,
        radius_m=radius,
        length_m=length,
        direction=1 if direction == "ccw" else -1,
        laps=int(laps),
        duration_s=duration or None,
        offset_x_m=_number(args, "offset_x"),
        offset_y_m=_number(args, "offset_y"),
        offset_heading_rad=math.radians(_number(args, "offset_heading")),
    )
    try:
        return spec.wire_fields()
    except TrajectoryError as exc:
        allowed = exc.allowed()
        if exc.attribute in TRAJ_ENTRIES and allowed is not None:
            raise UiError(
                f"{TRAJ_ENTRIES[exc.attribute]} is out of range: allowed {allowed}"
            ) from None
        raise UiError(f"trajectory out of range: {exc}") from None


def param_wire(p: ParamDef, text: object) -> int:
    """The wire value the robot is sent for an entry of the parameter table.

    The range is deliberately *not* checked here: the robot is the judge, and its NACK
    (``out_of_range``) is what the page shows. Only what cannot be sent at all is refused.
    """
    if p.enum is not None:
        names = SCHEMA.enums[p.enum].by_name()
        if isinstance(text, str) and text in names:
            return int(names[text])
        try:
            return int(str(text))
        except ValueError:
            raise UiError(f"{text!r} is not one of {range_text(p)}") from None
    try:
        x = float(str(text).strip())
    except ValueError:
        raise UiError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise UiError(f"{text!r} is not a finite number")
    wire = round(x / p.scale)
    if not -(2**31) <= wire < 2**31:
        raise UiError(f"{text!r} does not fit the protocol's 32-bit value")
    return wire


def param_row(p: ParamDef, value: int | None) -> dict[str, Any]:
    """One row of the page's parameter table (physical units)."""
    return {
        "id": p.id,
        "name": p.name,
        "unit": p.unit,
        "range": range_text(p),
        "default": to_physical(p, p.default),
        "description": p.description,
        "value": None if value is None else to_physical(p, value),
        "enum": [v.name for v in SCHEMA.enums[p.enum].values] if p.enum else None,
        "decimals": decimals(p),
    }


@dataclass
class Bridge:
    """The link to one robot behind ``url`` (any port the other tools take)."""

    url: str | None
    log_dir: Path
    hello_timeout: float = 5.0
    err: TextIO | None = None
    conn: Connection = field(init=False)
    frames: collections.deque[Frame] = field(
        default_factory=lambda: collections.deque(maxlen=FRAME_BUFFER)
    )
    #: Notices for the pages (link lost/back, parameter changes, recording); drained by the server.
    events: collections.deque[dict[str, Any]] = field(default_factory=collections.deque)
    link: str = "connecting"  # connected | lost
    link_detail: str = ""
    params: dict[int, int] = field(default_factory=dict)  # id -> wire value
    status: dict[str, int] = field(default_factory=dict)
    hello_text: str = ""
    simulator: bool = False
    recorder: Recorder | None = None
    recording: str | None = None  # file name while recording
    dropped_frames: int = 0
    _streamed: set[str] = field(default_factory=set)
    _last: dict[str, Message] = field(default_factory=dict)
    _cmds: queue.Queue[tuple[str, dict[str, Any], concurrent.futures.Future[Any]]] = field(
        default_factory=queue.Queue
    )
    _stop: threading.Event = field(default_factory=threading.Event)
    _estop_now: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None
    _next_status: float = 0.0
    _keep: KeepAlive = field(default_factory=lambda: KeepAlive(KEEPALIVE_S))
    _lost_at: float | None = None
    _reopening: list[Received] | None = None  # messages received while the port reopens

    def __post_init__(self) -> None:
        self.conn = Connection(self.url, hello_timeout=self.hello_timeout, log=self.err)
        self._streamed = set(table.streamed_messages())
        self.conn.on_message = self._on_message

    # ---- life ----
    def open(self) -> None:
        """Open the port and read the parameter table (in the caller's thread, before `start`).

        Raises
        ------
        LinkError, PortError
            The port cannot be opened, no HELLO, another firmware: the message says why.
        """
        self.conn.open()
        self._connected()

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="fuzzydrive-ui-link", daemon=True)
        self._thread.start()

    def stop(self, disarm: bool = True) -> None:
        """Stop the link thread; first DISARM if the robot is armed (best effort)."""
        if disarm and self._thread is not None and self._thread.is_alive():
            with contextlib.suppress(Exception):
                if self.state_name() == "armed":
                    self.submit("disarm").result(timeout=3.0)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        if self.recorder is not None:
            self._rec_stop()
        self.conn.close()

    def submit(self, op: str, **args: Any) -> concurrent.futures.Future[Any]:
        """Queue a command for the link thread; the future gives its result or `UiError`."""
        fut: concurrent.futures.Future[Any] = concurrent.futures.Future()
        if op == "estop":
            # sent at the next byte read even if a slow command is running (then ACKed in turn)
            self._estop_now.set()
        if self._stop.is_set():
            fut.set_exception(UiError("the ground station is stopping"))
        else:
            self._cmds.put((op, args, fut))
        return fut

    # ---- what the server reads ----
    def state_name(self) -> str | None:
        """The robot's safety state from the last TELEMETRY (None before one)."""
        s = table.STATUS["state"]
        m = self._last.get(s.message)
        if m is None:
            return None
        return SCHEMA.enums["SafetyState"].by_value().get(int(m[s.field]))

    def snapshot(self) -> dict[str, Any]:
        """The link's state for a page: connection, HELLO, counters, parameters, recording."""
        return {
            "link": self.link,
            "link_detail": self.link_detail,
            "port": str(self.conn.url),
            "hello": self.hello_text,
            "simulator": self.simulator,
            "host": self.conn.summary(),
            "status": self.status,
            "recording": self.recording,
            "logs": self.logs(),
        }

    def param_table(self) -> list[dict[str, Any]]:
        return [param_row(p, self.params.get(p.id)) for p in SCHEMA.params]

    def logs(self) -> list[str]:
        if not self.log_dir.is_dir():
            return []
        return sorted(p.name for p in self.log_dir.glob("*.csv"))

    # ---- the link thread ----
    def _on_message(self, r: Received) -> None:
        try:
            self._received(r)
        except KeyboardInterrupt:
            # Ctrl-C / SIGTERM postponed by the recorder's atomic section lands in this thread:
            # hand it to the main thread, which stops the server (and disarms)
            _thread.interrupt_main()

    def _received(self, r: Received) -> None:
        msg = r.msg
        if self._estop_now.is_set():
            self._estop_now.clear()
            with contextlib.suppress(LinkError):
                self.conn.send("ESTOP")
        if self._reopening is not None:
            self._reopening.append(r)  # logged after the gap row, in the new segment
        elif self.recorder is not None:
            self._rec_handle(r)
        if msg.name == "TELEMETRY":
            # A keep-alive every KEEPALIVE_S of robot time (so a fast simulator too), repeated
            # while its STATUS is lost: a page that only watches must not let the robot's
            # host_timeout disarm it.
            t_s = int(msg["t_ms"]) / 1000.0
            if self._keep.due(t_s):
                self._keep.sent(t_s)
                with contextlib.suppress(LinkError):
                    self.conn.send("STATUS_REQUEST")
        else:
            self._keep.saw(msg)
        if msg.name in self._streamed:
            self._last[msg.name] = msg
            if len(self.frames) == self.frames.maxlen:
                self.dropped_frames += 1
            self.frames.append(Frame(time.time(), msg.name, list(msg.fields.values())))
        elif is_boot_hello(msg) and self.link == "connected" and self.conn.hello is not None:
            self.events.append({"type": "notice", "text": "the robot restarted (boot HELLO)"})

    def _rec_handle(self, r: Received) -> None:
        if self.recorder is not None:
            try:
                self.recorder.handle(r)
            except OSError as exc:
                self._rec_failed(exc)

    def _connected(self) -> None:
        assert self.conn.hello is not None
        self.hello_text = hello_text(self.conn.hello)
        self.simulator = is_simulator(self.conn.hello)
        self.link, self.link_detail = "connected", ""
        self._read_params()
        self.events.append({"type": "link"})

    def _read_params(self) -> None:
        for p in SCHEMA.params:
            with contextlib.suppress(CommandRefused):
                self.params[p.id] = int(self.conn.param_get(p.id)["value"])
        self.events.append({"type": "params"})

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                if self.conn.port is None:
                    self._reconnect()
                    continue
                self.conn.poll_timed(0.02)  # everything goes through _on_message
                self._commands()
                now = time.monotonic()
                if now >= self._next_status:
                    self._next_status = now + STATUS_EVERY_S
                    with contextlib.suppress(LinkError):
                        self.status = dict(self.conn.status().fields)
            except PortLost as exc:
                self._port_lost(str(exc))
            except (LinkError, PortError) as exc:  # e.g. another firmware came back
                self._port_lost(str(exc))
        self._commands(refuse="the ground station is stopping")

    def _port_lost(self, why: str) -> None:
        self.conn.close()
        if self.link != "lost":
            self.link, self.link_detail = "lost", why
            self._lost_at = time.monotonic()
            self.events.append({"type": "link"})
            if self.err is not None:
                print(f"fuzzydrive ui: {why}; waiting for it to come back", file=self.err)

    def _reconnect(self) -> None:
        """One short attempt to reopen the lost port (commands meanwhile are refused)."""
        self._commands(refuse=f"the robot's port is lost ({self.link_detail})")
        self._reopening = []
        try:
            self.conn.reopen(give_up_at=time.monotonic() + 0.3)
        except PortLost:
            self._reopening = None
            return
        except LinkError as exc:
            self._reopening = None
            self.conn.close()
            self.link_detail = str(exc)
            self.events.append({"type": "link"})
            self._stop.wait(0.5)
            return
        early, self._reopening = self._reopening, None
        lost_at = self._lost_at or time.monotonic()
        rec = self.recorder
        if rec is not None and rec.writer is not None:
            # the same gap row and new segment as `fuzzydrive log` writes (Recorder._outage)
            t0 = rec._t0
            rec.writer.gap(
                lost_at - t0,
                time.monotonic() - t0,
                f"port_lost ({self.link_detail}); reopened: {hello_text(self.conn.hello)}"
                if self.conn.hello is not None
                else f"port_lost ({self.link_detail})",
            )
            rec._new_segment()
            rec._hello = None
        for r in early:
            self._rec_handle(r)
        if self.err is not None:
            print("fuzzydrive ui: the robot's port is back", file=self.err)
        self._connected()

    def _commands(self, refuse: str | None = None) -> None:
        while True:
            try:
                op, args, fut = self._cmds.get_nowait()
            except queue.Empty:
                return
            if refuse is not None:
                fut.set_exception(UiError(refuse))
                continue
            try:
                fut.set_result(self._do(op, args))
            except CommandRefused as exc:
                fut.set_exception(
                    UiError(f"refused by the robot: {exc.code_name} ({exc.description})")
                )
            except PortLost as exc:
                fut.set_exception(UiError(f"the robot's port is lost ({exc})"))
                self._port_lost(str(exc))
                self._commands(refuse=f"the robot's port is lost ({exc})")
                return
            except (LinkError, PortError, UiError) as exc:
                fut.set_exception(UiError(str(exc)))
            except OSError as exc:
                fut.set_exception(UiError(f"cannot write the log: {exc}"))

    # ---- commands (link thread) ----
    def _do(self, op: str, args: dict[str, Any]) -> Any:
        simple: dict[str, str] = {
            "arm": "ARM",
            "disarm": "DISARM",
            "estop": "ESTOP",
            "clear_fault": "CLEAR_FAULT",
            "stop_trajectory": "STOP_TRAJECTORY",
        }
        if op in simple:
            if op == "estop":
                self._estop_now.clear()  # sent now, with its ACK awaited
            self.conn.command(simple[op])
            return None
        handler: dict[str, Callable[[dict[str, Any]], Any]] = {
            "mode": self._mode,
            "start": self._start,
            "param_set": self._param_set,
            "param_save": lambda a: self._eeprom("PARAM_SAVE"),
            "param_load": lambda a: self._eeprom("PARAM_LOAD"),
            "param_reset": lambda a: self._eeprom("PARAM_RESET"),
            "params_read": lambda a: self._read_params(),
            "rec_start": lambda a: self._rec_start(),
            "rec_stop": lambda a: self._rec_stop(),
        }
        if op not in handler:
            raise UiError(f"unknown command {op!r}")
        return handler[op](args)

    def _mode(self, args: dict[str, Any]) -> None:
        controller = _enum_value("ControllerMode", args.get("controller"))
        inner = _enum_value("InnerLoopMode", args.get("inner"))
        self.conn.command("SET_MODE", controller=controller, inner=inner)
        for name, v in (("controller_mode", controller), ("inner_mode", inner)):
            self.params[SCHEMA.param(name).id] = v
        self.events.append({"type": "params"})

    def _start(self, args: dict[str, Any]) -> None:
        self.conn.command("START_TRAJECTORY", **trajectory_fields(args))

    def _param_set(self, args: dict[str, Any]) -> Any:
        try:
            p = SCHEMA.param(str(args.get("name")))
        except KeyError:
            raise UiError(f"unknown parameter {args.get('name')!r}") from None
        wire = param_wire(p, args.get("value"))
        try:
            v = self.conn.param_set(p.id, wire)
        except CommandRefused as exc:
            raise UiError(
                f"refused by the robot: {exc.code_name} ({exc.description}); "
                f"allowed {range_text(p)}{' ' + p.unit if p.unit else ''}"
            ) from None
        self.params[p.id] = int(v["value"])
        self.events.append({"type": "params"})
        return param_row(p, self.params[p.id])

    def _eeprom(self, name: str) -> None:
        self.conn.command(name)
        if name != "PARAM_SAVE":
            self._read_params()

    # ---- recording ----
    def _rec_start(self) -> str:
        if self.recorder is not None:
            raise UiError(f"already recording to {self.recording}")
        self.log_dir.mkdir(parents=True, exist_ok=True)
        name = time.strftime("ui-%Y%m%d-%H%M%S.csv", time.gmtime())
        n = 1
        while (self.log_dir / name).exists():
            n += 1
            name = time.strftime(f"ui-%Y%m%d-%H%M%S-{n}.csv", time.gmtime())
        rec = Recorder(self.conn, self.log_dir / name, meta={"recorded_by": "fuzzydrive ui"})
        rec.start()
        self.recorder, self.recording = rec, name
        self.events.append({"type": "link"})
        return name

    def _rec_stop(self) -> dict[str, Any]:
        rec, self.recorder, name = self.recorder, None, self.recording
        self.recording = None
        if rec is None:
            raise UiError("not recording")
        summary = rec.finish()
        self.events.append({"type": "link"})
        return {"file": name, "rows": summary["rows"]}

    def _rec_failed(self, exc: OSError) -> None:
        name = self.recording
        self.recorder, self.recording = None, None
        self.events.append({"type": "notice", "text": f"recording {name} stopped: {exc}"})
        self.events.append({"type": "link"})
