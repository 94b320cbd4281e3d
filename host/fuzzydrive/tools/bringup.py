"""What `check`, `calibrate` and `identify` share: parameters in SI units, open-loop wheel tests
and on-board trajectories recorded tick by tick, and where the true pose comes from.

The true pose is the simulator's ground truth when the port publishes it (SIM_GROUND_TRUTH);
on a robot it is what the user measures and types in (`ask`). Everything the commands change on
the robot goes through PARAM_SET; `Session.restore` puts back what a command only borrowed
(the diagnostic frame's rate, the wiring parameters during a check).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
import numpy.typing as npt

from fuzzydrive.client import CommandRefused, Connection, LinkError, PortError
from fuzzydrive.client.params import lookup, to_physical, to_wire
from fuzzydrive.errors import CliError
from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive.session.safety import safe_disarm
from fuzzydrive.tools.run import arm_and_start

FloatArray = npt.NDArray[np.float64]
TSTATE = DEFAULT.enums["TrajectoryState"]
KIND = DEFAULT.enums["TrajectoryKind"]

#: Bridge voltage drop of each driver the firmware is built for [V] (datasheet typicals; the
#: simulator's driver model uses the same).
DRIVER_DROP_V = {"l298n": 2.0, "tb6612": 0.3, "drv8833": 0.3}


class BringupError(Exception):
    """A step that cannot go on (the message says what to do)."""


@dataclass
class Recording:
    """Frames of one test, in order: fast telemetry, diagnostics, ground truth."""

    telemetry: list[Message] = field(default_factory=list)
    diag: list[Message] = field(default_factory=list)
    diag_t_ms: list[int] = field(default_factory=list)  # the tick of each (its TELEMETRY's t_ms)
    truth: list[Message] = field(default_factory=list)

    def odometry(self) -> FloatArray:
        """(n, 3) odometry poses [m, m, rad] of the fast telemetry."""
        return np.array(
            [(m["x_mm"] / 1000, m["y_mm"] / 1000, m["theta_mrad"] / 1000) for m in self.telemetry],
            dtype=np.float64,
        ).reshape(-1, 3)

    def wheel_speeds(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(t [s] from the first, left, right [m/s]) of the diagnostic frames."""
        t = np.array(self.diag_t_ms, dtype=np.float64) / 1000
        t = t - t[0] if len(t) else t
        vl = np.array([m["v_meas_l_mm_s"] / 1000 for m in self.diag], dtype=np.float64)
        vr = np.array([m["v_meas_r_mm_s"] / 1000 for m in self.diag], dtype=np.float64)
        return t, vl, vr

    def truth_pose(self, index: int) -> tuple[float, float, float] | None:
        if not self.truth:
            return None
        m = self.truth[index]
        return m["x_um"] / 1e6, m["y_um"] / 1e6, m["theta_urad"] / 1e6


@dataclass
class Session:
    """A connected robot for a bring-up command; parameters in host (SI) units."""

    conn: Connection
    out: TextIO = sys.stderr
    _borrowed: dict[str, int] = field(default_factory=dict)

    @property
    def has_truth(self) -> bool:
        """The port is a simulator publishing its true pose."""
        assert self.conn.hello is not None
        return bool(int(self.conn.hello["flags"]) & int(DEFAULT.enums["HelloFlags"]["SIMULATOR"]))

    def get(self, name: str) -> float | int | str:
        p = lookup(name)
        return to_physical(p, int(self.conn.param_get(p.id)["value"]))

    def get_wire(self, name: str) -> int:
        return int(self.conn.param_get(lookup(name).id)["value"])

    def set(self, name: str, value: object) -> None:
        p = lookup(name)
        self.conn.param_set(p.id, to_wire(p, value))

    def borrow(self, name: str, value: object) -> None:
        """Set a parameter for the command's duration (`restore` puts the old value back)."""
        if name not in self._borrowed:
            self._borrowed[name] = self.get_wire(name)
        self.set(name, value)

    def restore(self) -> None:
        """Put back every borrowed parameter."""
        self.restore_except(())

    def restore_except(self, keep: tuple[str, ...]) -> None:
        """Put back the borrowed parameters but those in ``keep`` (which keep their new value)."""
        for name, wire in self._borrowed.items():
            if name not in keep:
                self.conn.param_set(lookup(name).id, wire)
        self._borrowed.clear()

    def recent_pose(self) -> tuple[float, float, float]:
        """The odometry pose of the next TELEMETRY frame [m, m, rad]."""
        m = self.conn.telemetry(timeout=5.0)
        return m["x_mm"] / 1000, m["y_mm"] / 1000, m["theta_mrad"] / 1000

    def driver(self) -> str:
        assert self.conn.hello is not None
        flags = int(self.conn.hello["build_flags"])
        for name in DRIVER_DROP_V:
            if flags & int(DEFAULT.enums["BuildFlags"][f"DRIVER_{name.upper()}"]):
                return name
        return "l298n"

    def keepalive(self) -> None:
        self.conn.send("STATUS_REQUEST")

    def record_until(
        self, done: Callable[[Message], bool], limit_s: float, settle_s: float = 0.0
    ) -> Recording:
        """Collect frames until a TELEMETRY frame satisfies ``done`` (then ``settle_s`` more of
        robot time), or ``limit_s`` of robot time; STATUS_REQUEST keep-alives meanwhile."""
        rec = Recording()
        t0: int | None = None
        end_ms: int | None = None
        last_keep = 0
        pending: list[Message] = []  # diagnostics wait for their tick's TELEMETRY (sent after)
        deadline = time.monotonic() + 10 * limit_s + 10  # a stalled link, not a slow sim
        while time.monotonic() < deadline:
            for m in self.conn.poll(0.02):
                if m.name == "TELEMETRY":
                    rec.telemetry.append(m)
                    t = int(m["t_ms"])
                    for d in pending:
                        rec.diag.append(d)
                        rec.diag_t_ms.append(t)
                    pending.clear()
                    t0 = t if t0 is None else t0
                    if t - last_keep >= 200:
                        last_keep = t
                        self.keepalive()
                    if end_ms is None and done(m):
                        end_ms = t + round(settle_s * 1000)
                    if (end_ms is not None and t >= end_ms) or t - t0 >= limit_s * 1000:
                        return rec
                elif m.name == "TELEMETRY_DIAG":
                    pending.append(m)
                elif m.name == "SIM_GROUND_TRUTH":
                    rec.truth.append(m)
        raise BringupError(f"no telemetry from {self.conn.url} for {limit_s:.0f} s of robot time")

    def motor_test(self, left: int, right: int, seconds: float) -> Recording:
        """Arm, drive the outputs open loop (MOTOR_TEST) and record until the test is done."""
        fields = {"left_duty": left, "right_duty": right, "duration_ms": round(seconds * 1000)}
        try:
            arm_and_start(self.conn, fields, "MOTOR_TEST")
        except CommandRefused as exc:
            raise BringupError(str(exc)) from None
        return self.record_until(_ran_then_stopped(), seconds + 2.0)

    def trajectory(self, fields: dict[str, int], limit_s: float) -> Recording:
        """Arm, START_TRAJECTORY and record until it is no longer running (then 0.5 s)."""
        try:
            arm_and_start(self.conn, fields)
        except CommandRefused as exc:
            raise BringupError(str(exc)) from None
        return self.record_until(_ran_then_stopped(), limit_s, settle_s=0.5)


@contextmanager
def session(conn: Connection, out: TextIO = sys.stderr) -> Iterator[Session]:
    """A bring-up session that always ends disarmed with its borrowed parameters put back.

    A step that cannot go on, a refusal, a lost link or a fit that fails becomes a one-line
    `CliError`; a disarm that fails says to power the motors off.
    """
    s = Session(conn, out)
    try:
        yield s
    except (BringupError, CommandRefused, LinkError, ValueError) as exc:
        raise CliError(str(exc)) from None
    finally:
        safe_disarm(conn, out)
        try:
            s.restore()  # what the command did not keep
        except (LinkError, PortError) as exc:
            print(f"fuzzydrive: WARNING: parameters not put back ({exc})", file=out)


def _ran_then_stopped() -> Callable[[Message], bool]:
    """A `record_until` condition: the trajectory was seen running and now is not (frames of
    the tick before the command still show the previous state)."""
    started = False

    def done(m: Message) -> bool:
        nonlocal started
        running = int(m["traj_state"]) == int(TSTATE["RUNNING"])
        started = started or running
        return started and not running

    return done


def ask(prompt: str, parse: Callable[[str], Any], out: TextIO = sys.stderr) -> Any:
    """Ask on the terminal until the answer parses; EOF is an error (use the simulator or
    --yes where a script has no one to answer)."""
    while True:
        print(prompt, end=" ", file=out, flush=True)
        line = sys.stdin.readline()
        if not line:
            raise BringupError("no answer on stdin")
        try:
            return parse(line.strip())
        except ValueError as exc:
            print(f"  {exc}; again", file=out)


def wait_for_enter(text: str, yes: bool, out: TextIO = sys.stderr) -> None:
    if yes:
        return
    ask(f"{text} Press Enter when ready.", lambda s: s, out)


def finite_numbers(n: int) -> Callable[[str], list[float]]:
    def parse(text: str) -> list[float]:
        parts = text.replace(",", " ").split()
        if len(parts) != n:
            raise ValueError(f"expected {n} number(s)")
        vals = [float(p) for p in parts]
        if not all(math.isfinite(v) for v in vals):
            raise ValueError("not a finite number")
        return vals

    return parse
