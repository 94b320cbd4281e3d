"""A connection to a robot (or the simulator): HELLO and schema check, commands, streams.

The host side of the serial protocol (docs/protocol.md). One thread, no background reader:
everything received while a command waits for its ACK is kept, in order, for the stream reader
(`poll`), so a logger loses nothing to commands it sends.
"""

from __future__ import annotations

import collections
import contextlib
import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, TextIO

import serial

from fuzzydrive.client.port import PortError, is_bare_pty, is_hardware, open_port
from fuzzydrive.protocol import DEFAULT, Codec, Message, hello_mismatch

#: Commands that can be repeated when their ACK is lost: doing them twice is doing them once.
#: ARM while armed is ACKed and changes nothing; a START_TRAJECTORY repeated with its sequence
#: number while the path it started runs (3 s at most) is ACKed without a restart; a repeated
#: MOTOR_TEST starts its time again (by one reply timeout).
RETRY_SAFE = frozenset(
    {
        "ARM",
        "START_TRAJECTORY",
        "MOTOR_TEST",
        "STATUS_REQUEST",
        "HELLO_REQUEST",
        "PARAM_GET",
        "PARAM_SET",
        "SET_MODE",
        "DISARM",
        "ESTOP",
        "STOP_TRAJECTORY",
        "PARAM_LOAD",
        "PARAM_RESET",
        "PARAM_SAVE",
        "TWIST",
    }
)

#: How long a command waits for its reply before it is sent again [s]. A robot answers within a
#: tick or two (20-40 ms) and a round trip on a USB or Bluetooth serial link adds tens of ms;
#: 0.25 s also keeps two repeats inside the robot's host_timeout (1 s by default), so a lost
#: frame between two commands does not disarm it.
REPLY_TIMEOUT_S = 0.25

#: Attempts of a `RETRY_SAFE` command before it times out (one every ``timeout``: 3 s in all).
#: On a link that loses one frame in six each way (1 % of the bytes dropped and 1 % corrupted)
#: a round trip fails one time in three, twelve attempts one time in 500,000.
RETRY_SAFE_ATTEMPTS = 12

#: Seconds an Uno's bootloader takes after the port opens (DTR reset) before the sketch runs.
UNO_BOOT_S = 2.0


class LinkError(Exception):
    """Base of the connection's errors; the message is meant for the user."""


class SchemaMismatch(LinkError):
    """The firmware speaks another protocol definition; the message says which side to update."""


class NoHello(LinkError):
    """No HELLO arrived: not a fuzzydrive firmware, wrong port or baud, or the robot is off."""


class CommandTimeout(LinkError):
    """A command got neither ACK nor NACK in time."""


class PortLost(LinkError):
    """The port vanished (unplugged, simulator stopped): a SerialException or OSError."""


class CommandRefused(LinkError):
    """The firmware answered NACK.

    Attributes
    ----------
    command : str
        The refused message, e.g. ``"ARM"``.
    code : int
        NACK code.
    code_name : str
        Its name in the definition, e.g. ``"out_of_range"``.
    description : str
        Its description in the definition.
    """

    def __init__(self, command: str, code: int, code_name: str, description: str) -> None:
        self.command, self.code, self.code_name, self.description = (
            command,
            code,
            code_name,
            description,
        )
        super().__init__(f"{command} refused by the robot: {code_name} ({description})")


@dataclass
class LinkStats:
    """What the host counted on the link (reported at the end of a log).

    Attributes
    ----------
    rx_frames : int
        Valid frames received.
    lost_frames : int
        Firmware frames missing from the received sequence numbers (dropped by the robot's TX
        ring, damaged on the line, or lost by the host); gaps across a reconnect are not counted
        here (see ``reconnects``).
    lost_sim_frames : int
        The same for the simulator-only messages (own sequence).
    crc_errors, framing_errors, overruns : int
        The host decoder's counters (docs/protocol.md).
    reconnects : int
        Times the port was reopened after it vanished.
    port_lost : int
        Times the port vanished.
    outage_s : float
        Total time without a port [s].
    """

    rx_frames: int = 0
    lost_frames: int = 0
    lost_sim_frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    overruns: int = 0
    reconnects: int = 0
    port_lost: int = 0
    outage_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Received:
    """A message and the host's monotonic clock when it was decoded [s]."""

    t_host: float
    msg: Message
    lost_before: int = 0


@dataclass
class _SeqTracker:
    last: int | None = None

    def gap(self, seq: int) -> int:
        g = 0 if self.last is None else (seq - self.last - 1) & 0xFF
        self.last = seq
        return g


@dataclass
class Connection:
    """A link to one robot or simulator behind a pyserial URL.

    Parameters
    ----------
    url : str or None
        pyserial URL (None: the first Arduino found).
    codec : Codec
        Protocol definition (the packaged one).
    hello_timeout : float
        Give up waiting for HELLO after this long [s].
    boot_wait : float, optional
        How long to wait for the boot HELLO before sending HELLO_REQUEST [s]; default 2 s on a
        USB serial device (the Uno resets when the port opens and its bootloader must not be
        fed bytes), 0.05 s otherwise.
    log : TextIO, optional
        Where the port choice is said (stderr).
    port : object, optional
        An already open pyserial port (then ``url`` is only used by `reopen`).

    Examples
    --------
    >>> with Connection("sim://?seed=1&speed=max") as robot:  # doctest: +SKIP
    ...     print(robot.hello["fw_major"], robot.status()["state"])
    """

    url: str | None
    codec: Codec = DEFAULT
    hello_timeout: float = 5.0
    boot_wait: float | None = None
    log: TextIO | None = None
    port: Any = None
    hello: Message | None = None
    stats: LinkStats = field(default_factory=LinkStats)
    on_message: Callable[[Received], None] | None = None
    _decoder: Any = None
    _pending: collections.deque[Received] = field(
        default_factory=lambda: collections.deque(maxlen=500_000)
    )
    _seq_out: int = 0
    _seq_fw: _SeqTracker = field(default_factory=_SeqTracker)
    _seq_sim: _SeqTracker = field(default_factory=_SeqTracker)
    opened_at: float = 0.0
    _lost_exc: PortLost | None = None
    _synced: bool = False
    _tx_synced: bool = False
    _armed: bool = False  # an ARM of ours was ACKed (and no DISARM since)

    # ---- opening ----
    def __enter__(self) -> Connection:
        if self.hello is None:
            self.open()
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        """Close the port; on an exception, first DISARM (best effort) if we armed the robot."""
        if exc_type is not None and self._armed and self.port is not None:
            with contextlib.suppress(LinkError, PortError):
                self.request("DISARM", timeout=0.3, retries=2)
        self.close()

    def open(self) -> Message:
        """Open the port, wait for HELLO (requesting it if none comes) and check the schema.

        Raises
        ------
        PortError, NoHello, SchemaMismatch
        """
        if self.port is None:
            self.port = open_port(self.url, log=self.log)
            if self.url is None:
                self.url = str(getattr(self.port, "port", None) or self.port.name)
        self._new_decoder()
        self._pending.clear()
        self._lost_exc = None
        self._tx_synced = False
        self.opened_at = time.monotonic()
        hello = self._wait_hello()
        why = hello_mismatch(hello, self.codec.schema)
        if why is not None:
            self.close()
            raise SchemaMismatch(f"refusing to talk to this robot: {why}")
        self.hello = hello
        return hello

    def _new_decoder(self) -> None:
        if self._decoder is not None:
            c = self._decoder.counters
            self.stats.crc_errors += c.crc_errors
            self.stats.framing_errors += c.framing_errors
            self.stats.overruns += c.overruns
        self._decoder = self.codec.decoder()
        self._synced = False
        self._seq_fw = _SeqTracker()
        self._seq_sim = _SeqTracker()

    def _wait_hello(self) -> Message:
        url = self.url or ""
        boot = self.boot_wait
        if boot is None:
            boot = UNO_BOOT_S if is_hardware(url) else 0.05
        start = time.monotonic()
        next_request = start + boot
        deadline = start + max(self.hello_timeout, boot + 0.5)
        requests = 0
        while True:
            now = time.monotonic()
            hello: Message | None = None
            for r in self._read(0.05):
                if hello is None and r.msg.name == "HELLO":
                    hello = r.msg
                else:
                    self._pending.append(r)
            if hello is not None:
                return hello
            if now >= deadline:
                break
            if now >= next_request:
                self._write(self.codec.encode_frame("HELLO_REQUEST", self._next_seq()))
                requests += 1
                next_request = now + REPLY_TIMEOUT_S  # as a command is repeated
        crc = self._decoder.counters.crc_errors
        hint = (
            f" ({crc} frames with a bad CRC arrived: a firmware built from another protocol "
            "definition whose HELLO was not seen, or line noise)"
            if crc
            else ""
        )
        raise NoHello(
            f"no HELLO from {url} within {deadline - start:.1f} s ({requests} HELLO_REQUEST sent)"
            f"{hint}: is it a fuzzydrive firmware at 115200 baud? (`fuzzydrive flash` to flash it)"
        )

    def close(self) -> None:
        """Close the port (counters are kept)."""
        if self.port is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self.port.close()
            self.port = None

    def reopen(self, give_up_at: float | None = None, interval: float = 0.25) -> Message:
        """After `PortLost`: reopen the same URL until it is back and sends HELLO.

        Parameters
        ----------
        give_up_at : float, optional
            ``time.monotonic()`` after which to stop trying (default: try forever).
        interval : float
            Pause between attempts [s].

        Raises
        ------
        PortLost
            Still gone at ``give_up_at``.
        SchemaMismatch
            It came back with another firmware.
        """
        self.close()
        if self.url is None:
            raise PortLost("cannot reopen: the port has no URL")
        if is_bare_pty(self.url):
            # A pseudo-terminal is gone for good once its server closed it, and its number is
            # soon given to another program's pty: reopening it would talk to a stranger.
            raise PortLost(
                f"{self.url} did not come back (a pseudo-terminal does not return once its "
                "server closed it; give the simulator's --link path to reconnect to a restarted "
                "simulator)"
            )
        t0 = time.monotonic()
        while True:
            try:
                self.port = open_port(self.url, log=self.log)
                hello = self.open()
            except (PortError, NoHello, PortLost):
                self.close()
                if give_up_at is not None and time.monotonic() >= give_up_at:
                    self.stats.outage_s += time.monotonic() - t0
                    raise PortLost(f"{self.url} did not come back") from None
                time.sleep(interval)
                continue
            self.stats.reconnects += 1
            self.stats.outage_s += time.monotonic() - t0
            return hello

    # ---- bytes ----
    def _next_seq(self) -> int:
        s = self._seq_out
        self._seq_out = (s + 1) & 0xFF
        return s

    def _lost(self, where: str, exc: BaseException) -> PortLost:
        self.close()
        self.stats.port_lost += 1
        return PortLost(f"port {self.url} lost while {where}: {exc}")

    def _write(self, data: bytes) -> None:
        if self.port is None:
            raise PortLost(f"port {self.url} is closed")
        if not self._tx_synced:
            # A 0x00 before the first frame ends whatever a previous client or a glitch at
            # open left in the robot's decoder, so that frame is not lost (docs/protocol.md).
            data = b"\x00" + data
            self._tx_synced = True
        try:
            self.port.write(data)
            self.port.flush()
        except (serial.SerialException, OSError) as exc:
            raise self._lost("writing", exc) from exc

    def _read(self, timeout: float) -> list[Received]:
        if self.port is None:
            raise PortLost(f"port {self.url} is closed")
        try:
            if self.port.timeout != timeout:  # pyserial reconfigures the tty on every set
                self.port.timeout = timeout
            n = self.port.in_waiting
            data = self.port.read(n if n > 0 else 1)
            if data:
                n = self.port.in_waiting
                if n > 0:
                    data += self.port.read(n)
        except (serial.SerialException, OSError, TypeError) as exc:
            # TypeError: pyserial's posix read() on a closed fd inside select().
            raise self._lost("reading", exc) from exc
        if not data:
            return []
        now = time.monotonic()
        out: list[Received] = []
        for msg in self._decode(data):
            self.stats.rx_frames += 1
            tracker = self._seq_sim if msg.msg_id >= 0xE0 else self._seq_fw
            if msg.name == "HELLO":
                tracker.last = msg.seq  # a boot HELLO restarts the sequence
                gap = 0
            else:
                gap = tracker.gap(msg.seq)
            if msg.msg_id >= 0xE0:
                self.stats.lost_sim_frames += gap
            else:
                self.stats.lost_frames += gap
            r = Received(now, msg, gap)
            if self.on_message is not None:
                self.on_message(r)
            out.append(r)
        return out

    def _decode(self, data: bytes) -> list[Message]:
        if self._synced:
            return list(self._decoder.feed(data))
        # Opened mid-stream: the bytes before the first delimiter may be the tail of a frame.
        # A valid frame there is kept; a torn one is not counted as a link error.
        i = data.find(b"\x00")
        if i < 0:
            return list(self._decoder.feed(data))
        msgs = list(self._decoder.feed(data[: i + 1]))
        c = self._decoder.counters
        c.crc_errors = c.framing_errors = c.overruns = 0
        self._synced = True
        return msgs + list(self._decoder.feed(data[i + 1 :]))

    @property
    def decoder_counters(self) -> dict[str, int]:
        """The host decoder's counters, summed over reconnects."""
        c = self._decoder.counters if self._decoder is not None else None
        return {
            "crc_errors": self.stats.crc_errors + (c.crc_errors if c else 0),
            "framing_errors": self.stats.framing_errors + (c.framing_errors if c else 0),
            "overruns": self.stats.overruns + (c.overruns if c else 0),
        }

    def summary(self) -> dict[str, Any]:
        """All counters as one dict (stats with the decoder counters folded in)."""
        d = self.stats.as_dict()
        d.update(self.decoder_counters)
        return d

    # ---- streams ----
    def poll_timed(self, timeout: float = 0.05) -> list[Received]:
        """Everything received so far (kept while commands waited) plus what arrives now."""
        out = list(self._pending)
        self._pending.clear()
        if self._lost_exc is not None:
            exc, self._lost_exc = self._lost_exc, None
            if not out:
                raise exc
            self._lost_exc = exc
            return out
        try:
            out += self._read(0.0 if out else timeout)
        except PortLost as exc:
            if not out:
                raise
            self._lost_exc = exc  # deliver what was received first; raise on the next call
        return out

    def poll(self, timeout: float = 0.05) -> list[Message]:
        """Messages received (see `poll_timed`), without times."""
        return [r.msg for r in self.poll_timed(timeout)]

    def stream(
        self, names: Iterable[str] = ("TELEMETRY",), duration: float | None = None
    ) -> Iterator[Received]:
        """Received messages of the given names, for ``duration`` wall seconds (None: forever)."""
        wanted = set(names)
        end = None if duration is None else time.monotonic() + duration
        while end is None or time.monotonic() < end:
            for r in self.poll_timed():
                if r.msg.name in wanted:
                    yield r

    def send(self, name: str, /, **fields: int) -> int:
        """Send one message; return its sequence number (no waiting)."""
        seq = self._next_seq()
        self._write(self.codec.encode_frame(name, seq, **fields))
        return seq

    def send_pose(
        self, x_m: float, y_m: float, theta_rad: float, age_s: float = 0.0, *, reset: bool = False
    ) -> int:
        """Send one POSE_FIX (an external pose in the odometry's frame); no waiting, no ACK.

        A stream (e.g. a camera's 10 Hz): the robot fuses each fix with its ``pose_gain``
        parameter (0, the default: fusion off) and rejects outliers (``pose_gate``);
        TELEMETRY_DIAG counts both (``pose_fixes``, ``pose_rejects``). Returns the sequence
        number.

        Parameters
        ----------
        x_m, y_m : float
            Position [m], within ±32.767 m.
        theta_rad : float
            Heading [rad], any value (wrapped).
        age_s : float
            How long ago the pose was measured [s], 0..0.239 (the robot's odometry history).
        reset : bool
            Adopt the pose outright (gain 1, no gate), e.g. once to put the odometry into the
            sensor's frame.

        Raises
        ------
        ValueError
            A position, age or heading outside the message's ranges.
        """
        if not all(math.isfinite(v) for v in (x_m, y_m, theta_rad, age_s)):
            raise ValueError("send_pose: x_m, y_m, theta_rad and age_s must be finite")
        b16 = round(theta_rad * 32768.0 / math.pi)
        b16 = (b16 + 32768) % 65536 - 32768
        return self.send(
            "POSE_FIX",
            x_mm=round(x_m * 1000.0),
            y_mm=round(y_m * 1000.0),
            theta_b16=b16,
            age_ms=round(age_s * 1000.0),
            flags=int(self.codec.schema.enums["PoseFixFlags"].by_name()["reset"]) if reset else 0,
        )

    # ---- commands ----
    def _nack(self, command: str, msg: Message) -> CommandRefused:
        code = int(msg["code"])
        edef = self.codec.schema.enums["NackCode"]
        names = edef.by_value()
        desc = {v.value: v.description for v in edef.values}
        return CommandRefused(
            command, code, names.get(code, f"code {code}"), desc.get(code, "unknown NACK code")
        )

    def request(
        self,
        name: str,
        reply: str | None = "ACK",
        *,
        match: Callable[[Message], bool] | None = None,
        then: str | None = None,
        timeout: float = REPLY_TIMEOUT_S,
        retries: int | None = None,
        fields: Mapping[str, int] | None = None,
        effect: Callable[[Message], bool] | None = None,
    ) -> Message:
        """Send ``name`` and wait for its reply.

        Parameters
        ----------
        name : str
            Message to send.
        reply : str
            Reply that completes it: ``"ACK"`` (matched by msg_id and seq), or a message name
            (e.g. ``"STATUS"``) accepted when ``match`` (if given) is true.
        then : str, optional
            A message expected after the ACK (PARAM_SET: PARAM_VALUE), matched by ``match``.
        timeout : float
            Per attempt [s].
        retries : int, optional
            Extra attempts when no reply comes, each the same frame with the same sequence
            number (the robot answers a repeat as the first); default
            ``RETRY_SAFE_ATTEMPTS - 1`` for `RETRY_SAFE` commands, else 0.
        fields : dict, optional
            The message's fields (wire units).
        effect : callable, optional
            True for a message that shows the command has taken effect (START_TRAJECTORY: a
            TELEMETRY with the trajectory running): it completes the request as its reply would,
            so that a lost ACK is not repeated into a robot that has moved on. The message is
            also kept for `poll`.

        Returns
        -------
        Message
            The reply (``then``'s message when given), or the message ``effect`` accepted.

        Raises
        ------
        CommandRefused
            NACK for this command.
        CommandTimeout, PortLost
        """
        mdef = self.codec.message_def(name)
        if retries is None:
            retries = RETRY_SAFE_ATTEMPTS - 1 if name in RETRY_SAFE else 0
        seq = self._next_seq()
        frame = self.codec.encode_frame(name, seq, **(fields or {}))
        acked = reply != "ACK"  # the reply message is accepted once this is true
        for _attempt in range(retries + 1):
            # Again after an ACK whose `then` (PARAM_VALUE) was lost: the robot sends both again.
            self._write(frame)
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                result: Message | None = None
                refused: CommandRefused | None = None
                for r in self._read(0.02):
                    msg = r.msg
                    if result is not None or refused is not None:
                        self._pending.append(r)  # keep the rest of the batch for poll()
                    elif (
                        msg.name in ("ACK", "NACK")
                        and msg["msg_id"] == mdef.id
                        and msg["seq"] == seq
                    ):
                        if msg.name == "NACK":
                            refused = self._nack(name, msg)
                        else:
                            acked = True
                            if name in ("ARM", "DISARM"):
                                self._armed = name == "ARM"
                            if then is None:
                                result = msg
                    elif (
                        acked
                        and msg.name == (then if reply == "ACK" else reply)
                        and (match is None or match(msg))
                    ):
                        result = msg
                    elif effect is not None and effect(msg):
                        result = msg
                        self._pending.append(r)
                    else:
                        self._pending.append(r)
                if refused is not None:
                    raise refused
                if result is not None:
                    return result
        what = f"{reply}" + (f" and {then}" if then else "")
        raise CommandTimeout(
            f"{name}: no {what} from the robot within {timeout:.2f} s x {retries + 1} attempt(s)"
        )

    def command(
        self,
        name: str,
        /,
        *,
        timeout: float = REPLY_TIMEOUT_S,
        retries: int | None = None,
        **fields: int,
    ) -> Message:
        """Send a command and wait for its ACK (NACK → `CommandRefused`)."""
        return self.request(name, "ACK", timeout=timeout, retries=retries, fields=fields)

    def status(self, timeout: float = REPLY_TIMEOUT_S) -> Message:
        """STATUS_REQUEST → STATUS."""
        return self.request("STATUS_REQUEST", "STATUS", timeout=timeout)

    def hello_request(self, timeout: float = REPLY_TIMEOUT_S) -> Message:
        """HELLO_REQUEST → HELLO."""
        return self.request("HELLO_REQUEST", "HELLO", timeout=timeout)

    def param_get(self, param_id: int, timeout: float = REPLY_TIMEOUT_S) -> Message:
        """PARAM_GET → PARAM_VALUE (wire units)."""
        return self.request(
            "PARAM_GET",
            "PARAM_VALUE",
            match=lambda m: m["id"] == param_id,
            timeout=timeout,
            fields={"id": param_id},
        )

    def param_set(self, param_id: int, value: int, timeout: float = REPLY_TIMEOUT_S) -> Message:
        """PARAM_SET → ACK, PARAM_VALUE (wire units); NACK out_of_range → `CommandRefused`."""
        return self.request(
            "PARAM_SET",
            "ACK",
            then="PARAM_VALUE",
            match=lambda m: m["id"] == param_id,
            timeout=timeout,
            fields={"id": param_id, "value": value},
        )

    def telemetry(self, timeout: float = 1.0) -> Message:
        """The next TELEMETRY frame (messages before it are dropped, those after kept)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got = self.poll_timed(0.02)
            for i, r in enumerate(got):
                if r.msg.name == "TELEMETRY":
                    self._pending.extendleft(reversed(got[i + 1 :]))
                    return r.msg
        raise CommandTimeout(f"no TELEMETRY within {timeout:.1f} s (telemetry_divider = 0?)")
