"""Telemetry to a log file while the link lives, dies and comes back (used by log and run)."""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fuzzydrive.client import Connection, PortLost, Received, SchemaMismatch
from fuzzydrive.errors import atomic
from fuzzydrive.protocol import DEFAULT, Message, bits_names, enum_name, is_boot_hello
from fuzzydrive.session.logfile import LogWriter, now_iso, row_from, telemetry_columns

#: A TELEMETRY clock that goes back to below this [ms] is a restart even without its HELLO.
RESTART_WINDOW_MS = 2000
#: A simulator whose first this many TELEMETRY frames come without SIM_GROUND_TRUTH has it off.
NO_TRUTH_AFTER = 3


def hello_text(h: Message) -> str:
    """One line describing a HELLO (firmware, protocol, hashes, loop rate, reset, flags)."""
    flags = ",".join(bits_names("HelloFlags", h["flags"])) or "none"
    return (
        f"firmware {h['fw_major']}.{h['fw_minor']}.{h['fw_patch']} protocol "
        f"{h['protocol_version']} schema 0x{h['schema_hash']:08X} gain_table "
        f"0x{h['gain_table_hash']:08X} loop {h['loop_rate_hz']} Hz reset "
        f"{enum_name('ResetCause', h['reset_cause'])} flags {flags}"
    )


def is_simulator(h: Message) -> bool:
    """Whether the HELLO is a simulator's (its flag)."""
    return bool(int(h["flags"]) & int(DEFAULT.enums["HelloFlags"]["SIMULATOR"]))


@dataclass
class Recorder:
    """Write every TELEMETRY frame of ``conn`` to ``path``; survive the port vanishing.

    Rows are flushed as they are written. With a simulator (HELLO flag), each row carries the
    ground truth of the same tick (SIM_GROUND_TRUTH with the same ``t_ms``). When the port
    vanishes, a ``# gap`` row is written and the port reopened when it returns (``reconnect``).
    When the robot restarts with the port open (watchdog, brown-out: its ``t_ms`` goes back),
    a zero-length ``# gap`` row and a new segment are written as well (``restarts``).
    """

    conn: Connection
    path: Path
    meta: dict[str, str] = field(default_factory=dict)
    reconnect: bool = True
    progress: TextIO | None = None
    writer: LogWriter | None = None
    segment: int = 0
    telemetry_rows: int = 0
    restarts: int = 0
    last: Message | None = None
    _t0: float = 0.0
    _held: Received | None = None
    _held_lost: int = 0
    _gt: dict[int, Message] = field(default_factory=dict)
    _lost_acc: int = 0
    _span_closed_s: float = 0.0
    _seg_first_ms: int | None = None
    _seg_last_ms: int | None = None
    _last_progress: float = field(default_factory=time.monotonic)
    _gt_wanted: bool = False
    _gt_known: bool = False  # the ``# ground_truth:`` line is written
    _no_gt_rows: int = 0
    _early: list[tuple[Received, int]] = field(default_factory=list)  # rows before that line
    _hello: Message | None = None
    _diag: Message | None = None  # the latest TELEMETRY_DIAG of this segment

    def start(self) -> None:
        assert self.conn.hello is not None
        self._t0 = self.conn.opened_at or time.monotonic()
        self._gt_wanted = is_simulator(self.conn.hello)
        meta = {
            "started": now_iso(),
            "port": str(self.conn.url),
            "hello": hello_text(self.conn.hello),
        }
        # A simulator may run without ground truth (sim://?truth=0, sim.ground_truth=false):
        # its ``# ground_truth:`` line is written once the first frames tell (`_truth_is`).
        self._gt_known = not self._gt_wanted
        if self._gt_known:
            meta["ground_truth"] = "no"
        meta.update(self.meta)
        self.writer = LogWriter(self.path, telemetry_columns(ground_truth=self._gt_wanted), meta)

    @property
    def elapsed_s(self) -> float:
        """Robot time logged (telemetry clock, summed over segments) plus outages [s]."""
        cur = 0.0
        if self._seg_first_ms is not None and self._seg_last_ms is not None:
            cur = (self._seg_last_ms - self._seg_first_ms) / 1000.0
        return self._span_closed_s + cur + self.conn.stats.outage_s

    def _write(self, r: Received, lost: int, gt: Message | None) -> None:
        assert self.writer is not None
        sims = {"SIM_GROUND_TRUTH": gt} if gt is not None else None
        row = row_from(r.t_host - self._t0, self.segment, lost, r.msg, sims)
        with atomic():  # a Ctrl-C / SIGTERM between the two would miscount the end line
            self.writer.row(row)
            self.telemetry_rows += 1

    def _truth_is(self, present: bool) -> None:
        """Write the ``# ground_truth:`` line; without truth, rows are no longer held for it."""
        assert self.writer is not None
        self._gt_known = True
        self.writer.comment(f"ground_truth: {'yes' if present else 'no'}")
        for r, lost in self._early:
            self._write(r, lost, None)
        self._early.clear()
        if not present:
            self._gt_wanted = False
            self._flush_held()

    def _flush_held(self) -> None:
        # atomic: interrupted after the write but before the release, finish() wrote it twice
        with atomic():
            if self._held is not None:
                if self._gt_known:
                    self._write(self._held, self._held_lost, None)
                else:
                    self._early.append((self._held, self._held_lost))
                self._held = None

    def handle(self, r: Received) -> None:
        """Log one received message. Atomic: Ctrl-C / SIGTERM takes effect after it, so a row
        is never written without being counted and released (the finish would repeat it)."""
        with atomic():
            self._handle(r)

    def _handle(self, r: Received) -> None:
        msg = r.msg
        if msg.msg_id < 0xE0:
            self._lost_acc += r.lost_before
        if is_boot_hello(msg):  # a reply HELLO (anyone's HELLO_REQUEST) is no restart
            self._hello = msg
        elif msg.name == "TELEMETRY_DIAG":
            # the slow frame, sent just before its tick's TELEMETRY: its values go with that
            # row and the following ones until the next
            self._diag = msg
        elif msg.name == "TELEMETRY":
            if self._diag is not None:
                merged = {**self._diag.fields, **msg.fields}
                r = dataclasses.replace(r, msg=dataclasses.replace(msg, fields=merged))
                msg = r.msg
            self._flush_held()
            t = int(msg["t_ms"])
            last_ms = self._seg_last_ms
            # the clock went back (not the u32 wrap), after the boot HELLO or to a time just
            # after boot: not a damaged frame that passed the CRC by chance
            if (
                last_ms is not None
                and 0 < last_ms - t < 1 << 31
                and (self._hello is not None or t < RESTART_WINDOW_MS)
            ):
                self._restarted(r.t_host - self._t0, last_ms, t)
            self._hello = None
            if self._seg_first_ms is None:
                self._seg_first_ms = t
            self._seg_last_ms = t
            self.last = msg
            lost, self._lost_acc = self._lost_acc, 0
            if not self._gt_known and t not in self._gt:
                self._no_gt_rows += 1
                if self._no_gt_rows >= NO_TRUTH_AFTER:
                    self._truth_is(False)
            if not self._gt_wanted:
                self._write(r, lost, None)
            elif t in self._gt:
                self._write(r, lost, self._gt.pop(t))
            else:
                self._held, self._held_lost = r, lost
        elif msg.name == "SIM_GROUND_TRUTH":
            t = int(msg["t_ms"])
            if not self._gt_known:
                self._truth_is(True)
            if self._held is not None and int(self._held.msg["t_ms"]) == t:
                self._write(self._held, self._held_lost, msg)
                self._held = None
            else:
                self._gt[t] = msg
                if len(self._gt) > 64:
                    for k in sorted(self._gt)[:-32]:
                        del self._gt[k]

    def _restarted(self, at_s: float, last_ms: int, t_ms: int) -> None:
        """The robot's clock went back with the port open: it rebooted; a new segment."""
        assert self.writer is not None
        if not self._gt_known:
            self._truth_is(False)
        hello = f"; {hello_text(self._hello)}" if self._hello is not None else ""
        self.writer.gap(at_s, at_s, f"robot restarted (t_ms {last_ms} -> {t_ms}){hello}")
        self._new_segment()
        self.restarts += 1
        if self.progress is not None:
            print(f"\nfuzzydrive: the robot restarted{hello}", file=self.progress)

    def _new_segment(self) -> None:
        if self._seg_first_ms is not None and self._seg_last_ms is not None:
            self._span_closed_s += (self._seg_last_ms - self._seg_first_ms) / 1000.0
        self._seg_first_ms = self._seg_last_ms = None
        self.segment += 1
        self._gt.clear()

    def pump(self, timeout: float = 0.05, give_up_at: float | None = None) -> list[Received]:
        """Read and log what arrived; on a lost port, record the gap and reopen."""
        try:
            got = self.conn.poll_timed(timeout)
        except PortLost as exc:
            self._outage(str(exc), give_up_at)
            return []
        for r in got:
            self.handle(r)
        self._progress()
        return got

    def _outage(self, why: str, give_up_at: float | None) -> None:
        assert self.writer is not None
        if not self._gt_known:
            self._truth_is(False)
        self._flush_held()
        start = time.monotonic() - self._t0
        if self.progress is not None:
            print(f"\nfuzzydrive: {why}; waiting for it to come back", file=self.progress)
        if not self.reconnect:
            self.writer.gap(start, None, f"port_lost ({why})")
            raise PortLost(why)
        try:
            hello = self.conn.reopen(give_up_at=give_up_at)
        except PortLost:
            self.writer.gap(start, None, f"port_lost ({why})")
            raise
        except SchemaMismatch:
            self.writer.gap(start, None, "port came back with another firmware")
            raise
        except KeyboardInterrupt:
            self.writer.gap(start, None, f"port_lost ({why}); interrupted while waiting")
            raise
        end = time.monotonic() - self._t0
        self.writer.gap(start, end, f"port_lost ({why}); reopened: {hello_text(hello)}")
        self._new_segment()
        self._hello = None
        self._diag = None
        self._lost_acc = 0
        if self.progress is not None:
            print(f"fuzzydrive: reconnected after {end - start:.1f} s", file=self.progress)

    def _progress(self) -> None:
        """A progress line on stderr: redrawn twice a second on a terminal, else every 5 s."""
        out = self.progress
        if out is None:
            return
        tty = out.isatty()
        now = time.monotonic()
        if now - self._last_progress < (0.5 if tty else 5.0):
            return
        self._last_progress = now
        s = self.summary()
        text = (
            f"  {self.telemetry_rows} rows, {self.elapsed_s:7.1f} s, lost {s['lost_frames']}, "
            f"crc {s['crc_errors']}, reconnects {s['reconnects']}"
        )
        print(f"\r{text}   " if tty else text, end="" if tty else "\n", file=out, flush=True)

    def summary(self) -> dict[str, Any]:
        d = self.conn.summary()
        d["rows"] = self.telemetry_rows
        d["segments"] = self.segment + 1
        d["restarts"] = self.restarts
        d["duration_s"] = round(self.elapsed_s, 3)
        d["file"] = str(self.path)
        return d

    def finish(self) -> dict[str, Any]:
        """Write the last held row and the ``# end`` line; return the summary."""
        if self.writer is not None and not self._gt_known:
            self._truth_is(False)  # no SIM_GROUND_TRUTH frame arrived at all
        self._flush_held()
        s = self.summary()
        if self.writer is not None:
            self.writer.close(s)
        if self.progress is not None and self.progress.isatty():
            print(file=self.progress)
        return s


#: A STATUS_REQUEST every this many seconds of robot time keeps the robot's host_timeout (default
#: 1 s) from disarming it while this host only listens.
KEEPALIVE_S = 0.2
#: A keep-alive whose STATUS has not come back after this long [s] is sent again: on a noisy link
#: several in a row can be lost (a corrupted 0x00 delimiter also takes the next frame with it),
#: and a repeat costs the link only when one was lost. The answer takes two ticks (20 ms each).
KEEPALIVE_REPEAT_S = 0.08


class KeepAlive:
    """When to send the STATUS_REQUEST that keeps a robot's host_timeout from disarming it.

    Due every ``period_s`` of robot time (the telemetry's clock, which lost frames do not slow)
    or of wall time when that is longer (no telemetry yet, a robot whose clock restarted), and
    again after ``repeat_s`` while the last one's STATUS has not come back. ``start_s``: count
    the first period from this robot time (None: the first one is due at once). Used by
    `record` and the ground station.
    """

    def __init__(
        self, period_s: float, repeat_s: float = KEEPALIVE_REPEAT_S, start_s: float | None = None
    ) -> None:
        self.period_s = period_s
        self.repeat_s = repeat_s
        self._started = start_s is not None
        self._robot_s = start_s
        self._wall = time.monotonic()
        self.answered = True

    def due(self, robot_s: float | None, now: float | None = None) -> bool:
        """Whether one should go out now (``robot_s``: the robot's clock [s], None unknown)."""
        if not self._started:
            return True
        since = (time.monotonic() if now is None else now) - self._wall
        if robot_s is not None and self._robot_s is not None:
            since = max(since, robot_s - self._robot_s)
        return since >= self.period_s or (not self.answered and since >= self.repeat_s)

    def sent(self, robot_s: float | None, now: float | None = None) -> None:
        """One went out at robot time ``robot_s``."""
        self._started = True
        self._robot_s = robot_s
        self._wall = time.monotonic() if now is None else now
        self.answered = False

    def saw(self, msg: Message) -> None:
        """A received message: a STATUS answers the keep-alive."""
        if msg.name == "STATUS":
            self.answered = True


def record(
    conn: Connection,
    rec: Recorder,
    duration: float | None,
    stall_timeout: float,
    stop: Any = None,
    *,
    port_return_s: float | None = None,
    keepalive_s: float | None = None,
) -> str | None:
    """Pump ``rec`` until ``duration`` (robot time) or ``stop(rec)`` is true.

    A vanished port is waited for until ``duration`` is used up, and at most ``port_return_s``
    (None: no limit). With ``keepalive_s``, a STATUS_REQUEST goes out every that many seconds
    of robot time (the telemetry's clock, which lost frames do not slow), or of wall time when
    no telemetry comes, and again after `KEEPALIVE_REPEAT_S` while its STATUS has not come back,
    so that a robot driving for this host does not take it for lost (host_timeout). Returns an
    error text (stall or a port that never came back), else None.
    """
    last_rows, last_change = -1, time.monotonic()
    reconnects = conn.stats.reconnects
    keep = KeepAlive(keepalive_s, start_s=0.0) if keepalive_s else None
    try:
        while duration is None or rec.elapsed_s < duration:
            if keep is not None and conn.port and keep.due(rec.elapsed_s):
                keep.sent(rec.elapsed_s)
                conn.send("STATUS_REQUEST")
            give_up = None
            if duration is not None:
                give_up = time.monotonic() + max(0.0, duration - rec.elapsed_s)
            if port_return_s is not None:
                limit = time.monotonic() + port_return_s
                give_up = limit if give_up is None else min(give_up, limit)
            got = rec.pump(0.05, give_up_at=give_up)
            if keep is not None:
                for r in got:
                    keep.saw(r.msg)
            if stop is not None and stop(rec):
                break
            now = time.monotonic()
            # The stall clock restarts with every row and every reconnect (an outage is timed
            # by the reconnect logic, not taken for a stalled stream once the port is back).
            if rec.telemetry_rows != last_rows or conn.stats.reconnects != reconnects:
                last_rows, last_change = rec.telemetry_rows, now
                reconnects = conn.stats.reconnects
            elif now - last_change > stall_timeout and conn.port is not None:
                return f"no telemetry for {stall_timeout:.1f} s (telemetry_divider = 0?)"
    except PortLost as exc:
        return str(exc)
    return None


def print_summary(s: dict[str, Any], out: TextIO | None = None) -> None:
    print(
        f"fuzzydrive: {s['rows']} rows ({s['duration_s']:.1f} s) to {s['file']}; "
        f"lost frames {s['lost_frames']}, CRC errors {s['crc_errors']}, framing errors "
        f"{s['framing_errors']}, reconnects {s['reconnects']} (outage {s['outage_s']:.1f} s)",
        file=out if out is not None else sys.stderr,
    )
