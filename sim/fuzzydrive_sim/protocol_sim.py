"""pyserial URL handler ``sim://``: an in-process simulated robot behind the SerialBase API.

``serial.serial_for_url("sim://?seed=3&speed=max&disturbance=slip&robot=PATH")`` after
:func:`fuzzydrive_sim.urls.register`. Parameters (all optional):

``seed``        random seed, integer >= 0 (default 0)
``speed``       ``1`` (default; wall-clock paced, background thread), ``max`` or a factor
``disturbance`` ``nominal``, ``slip``, ``odobias`` or ``all`` (default: the robot file's)
``robot``       robot file path (default: ``sim/robots/default.toml``)
``set``         ``section.key=value`` override, repeatable (``set=wheels.diameter_error_left=0.01``)
``truth``       ``1`` (default) or ``0``: publish SIM_GROUND_TRUTH frames
``pose``        ``rate_hz,noise_m,latency_s[,jitter_s]``: an overhead camera sending POSE_FIX
                frames (`fuzzydrive_sim.camera`), e.g. ``pose=10,0.005,0.075``

With ``speed=max`` simulated time advances only when the reader wants data: :meth:`read`
runs ticks until it has the bytes asked for, and the read timeout is measured in *simulated*
seconds; ``in_waiting`` runs one tick when nothing is waiting, so polling loops progress.
With a finite speed a background thread runs the ticks on the wall clock and buffers up to
``buffer_size`` bytes (the rest is dropped and counted in ``overflow_bytes``, like an OS
serial buffer nobody reads).
"""

from __future__ import annotations

import math
import threading
import time
import urllib.parse
from typing import Any

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from fuzzydrive_sim.camera import parse_pose_feedback
from fuzzydrive_sim.pacing import Pacer, parse_speed
from fuzzydrive_sim.robot import Robot, build_robot

#: Valid URL parameters.
URL_PARAMS = ("seed", "speed", "disturbance", "robot", "set", "truth", "pose")


def parse_sim_url(url: str) -> dict[str, Any]:
    """Options of a ``sim://`` URL (see the module docstring).

    Raises
    ------
    ValueError
        Wrong scheme, unknown parameter (the message lists the valid ones), repeated
        parameter, or a malformed value.
    """
    parts = urllib.parse.urlsplit(url)
    if parts.scheme.lower() != "sim":
        raise ValueError(f"expected a sim:// URL, got {url!r}")
    if parts.netloc or parts.path not in ("", "/"):
        raise ValueError(f"sim:// URL takes only ?parameters ({', '.join(URL_PARAMS)}): {url!r}")
    opts: dict[str, Any] = {
        "seed": 0,
        "speed": 1.0,
        "disturbance": None,
        "robot": None,
        "set": [],
        "truth": True,
        "pose": None,
    }
    query = urllib.parse.parse_qs(parts.query, keep_blank_values=True, strict_parsing=False)
    for key, values in query.items():
        if key not in URL_PARAMS:
            raise ValueError(
                f"sim:// URL: unknown parameter {key!r}; valid: {', '.join(URL_PARAMS)}"
            )
        if key != "set" and len(values) > 1:
            raise ValueError(f"sim:// URL: parameter {key!r} given {len(values)} times")
        v = values[0]
        if key == "seed":
            try:
                opts["seed"] = int(v)
            except ValueError:
                raise ValueError(f"sim:// URL: seed={v!r} is not an integer") from None
            if opts["seed"] < 0:
                raise ValueError(f"sim:// URL: seed={v!r} must be >= 0")
        elif key == "speed":
            opts["speed"] = parse_speed(v)
        elif key == "truth":
            if v not in ("0", "1"):
                raise ValueError(f"sim:// URL: truth={v!r}: expected 0 or 1")
            opts["truth"] = v == "1"
        elif key == "set":
            opts["set"] = list(values)
        elif key == "pose":
            try:
                opts["pose"] = parse_pose_feedback(v)
            except ValueError as exc:
                raise ValueError(f"sim:// URL: {exc}") from None
        else:
            opts[key] = v
    return opts


class Serial(SerialBase):  # type: ignore[misc]
    """A simulated robot as a pyserial port (settings such as baudrate are accepted, unused).

    Attributes
    ----------
    robot : Robot or None
        The simulated robot while open.
    buffer_size : int
        Receive buffer of the paced mode [bytes].
    overflow_bytes : int
        Bytes dropped because the receive buffer was full (paced mode).
    """

    is_open: bool
    _port: str | None
    _timeout: float | None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.robot: Robot | None = None
        self.buffer_size = 65536
        self.overflow_bytes = 0
        self._buf = bytearray()
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._speed = 1.0
        self._cancel = False
        super().__init__(*args, **kwargs)

    # ---- open / close ----
    def open(self) -> None:
        """Build the simulated robot from the URL and boot it (HELLO is the first data)."""
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise SerialException("Port is already open.")
        opts = self.from_url(self._port)
        overrides = list(opts["set"])
        if not opts["truth"]:
            overrides.append("sim.ground_truth=false")
        robot = self._build(opts, overrides)
        self.robot = robot
        self._speed = opts["speed"]
        self._buf = bytearray(robot.take_boot())
        self.overflow_bytes = 0
        self._stop.clear()
        self.is_open = True
        if math.isfinite(self._speed):
            self._thread = threading.Thread(target=self._run_paced, name="sim-robot", daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop the robot (its state is lost: a new open boots a new robot)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        with self._cond:
            self.is_open = False
            self._cond.notify_all()
        self.robot = None

    def _build(self, opts: dict[str, Any], overrides: list[str]) -> Robot:
        """The robot of the URL's options (the ``simavr://`` handler builds a PIL robot)."""
        return build_robot(
            robot=opts["robot"],
            disturbance=opts["disturbance"],
            seed=opts["seed"],
            overrides=overrides,
            pose_feedback=opts["pose"],
        )

    def _reconfigure_port(self, force_update: bool = False) -> None:
        """Port settings do not apply to the simulator (accepted and ignored)."""

    def from_url(self, url: str) -> dict[str, Any]:
        """Parse and check a ``sim://`` URL (pyserial convention)."""
        return parse_sim_url(url)

    # ---- the paced mode ----
    def _run_paced(self) -> None:
        robot = self.robot
        assert robot is not None
        pacer = Pacer(robot.period_ms / 1000.0, self._speed)
        while not self._stop.is_set():
            n = pacer.due()
            if n:
                with self._cond:
                    for _ in range(n):
                        self._append(robot.tick())
                    self._cond.notify_all()
            self._stop.wait(pacer.until_next())

    def _append(self, data: bytes) -> None:
        room = self.buffer_size - len(self._buf)
        if len(data) > room:
            self.overflow_bytes += len(data) - max(room, 0)
            data = data[: max(room, 0)]
        self._buf += data

    # ---- SerialBase interface ----
    @property
    def in_waiting(self) -> int:
        """Bytes waiting; at ``speed=max`` runs one tick first when none are."""
        if not self.is_open:
            raise PortNotOpenError()
        with self._cond:
            if not self._buf and self._thread is None and self.robot is not None:
                self._buf += self.robot.tick()
            return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        """Read up to ``size`` bytes, waiting at most ``timeout`` seconds.

        At ``speed=max`` the timeout is simulated time: ticks run until ``size`` bytes are
        available or ``timeout`` simulated seconds have passed (``timeout=0``: at most one
        tick, only when nothing is waiting; ``None``: until ``size`` bytes).
        """
        if not self.is_open:
            raise PortNotOpenError()
        with self._cond:
            self._cancel = False
            if self._thread is None:
                self._fill_virtual(size)
            else:
                self._wait_paced(size)
            out = bytes(self._buf[:size])
            del self._buf[:size]
            return out

    def _fill_virtual(self, size: int) -> None:
        robot = self.robot
        assert robot is not None
        timeout = self._timeout
        if len(self._buf) >= size:
            return
        if timeout is not None and timeout <= 0:
            if not self._buf:
                self._buf += robot.tick()
            return
        limit = math.inf if timeout is None else robot.t_s + timeout
        while len(self._buf) < size and robot.t_s < limit and not self._cancel:
            self._buf += robot.tick()

    def _wait_paced(self, size: int) -> None:
        timeout = self._timeout
        deadline = None if timeout is None else time.monotonic() + timeout
        while len(self._buf) < size and self.is_open and not self._cancel:
            if deadline is None:
                self._cond.wait()
            else:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Send bytes to the robot (delivered at the start of its next tick)."""
        if not self.is_open:
            raise PortNotOpenError()
        b = to_bytes(data)
        with self._cond:
            assert self.robot is not None
            self.robot.receive(b)
        return len(b)

    def flush(self) -> None:
        """Nothing to flush: writes go to the robot's receive queue at once."""

    def reset_input_buffer(self) -> None:
        """Discard the bytes received and not yet read."""
        if not self.is_open:
            raise PortNotOpenError()
        with self._cond:
            self._buf.clear()

    def reset_output_buffer(self) -> None:
        """Nothing is buffered on the way out."""
        if not self.is_open:
            raise PortNotOpenError()

    @property
    def out_waiting(self) -> int:
        """Always 0 (writes are handed to the robot at once)."""
        if not self.is_open:
            raise PortNotOpenError()
        return 0

    def cancel_read(self) -> None:
        """Make a blocked :meth:`read` return what it has."""
        self._cancel = True
        with self._cond:
            self._cond.notify_all()

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        """Always True."""
        return True

    @property
    def dsr(self) -> bool:
        """Always True."""
        return True

    @property
    def ri(self) -> bool:
        """Always False."""
        return False

    @property
    def cd(self) -> bool:
        """Always True."""
        return True
