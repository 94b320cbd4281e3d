"""`fuzzydrive jog`: drive the robot from the keyboard (streamed TWIST), with a live status line.

Keys: w/s or Up/Down change the forward speed by one step, a/d or Left/Right the turn rate,
space stops (both to zero), +/- make the steps larger or smaller, q or Esc disarms and quits.
The command is repeated every ``--period`` seconds, so the robot ramps to a stop by itself
``twist_timeout`` after the last one if this program dies. Ctrl-C, SIGTERM and any error disarm.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import select
import sys
import termios
import time
import tty
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, TextIO

from fuzzydrive.argtypes import positive
from fuzzydrive.client import CommandRefused, Connection, LinkError
from fuzzydrive.client.params import lookup, to_physical
from fuzzydrive.cliutil import add_port, connected, enum_name, formatter
from fuzzydrive.errors import CliError
from fuzzydrive.protocol import Message

EPILOG = """\
examples:
  fuzzydrive jog --port /dev/ttyACM0
  fuzzydrive jog --port /tmp/robot --speed-step 0.1 --turn-step 0.5

Wheels off the ground for the first try; lower pwm_limit (`fuzzydrive param set pwm_limit 120`)
to keep a miswired robot gentle.
"""

#: Key sequences (a terminal sends arrows as escape sequences) -> action.
KEYS: dict[bytes, str] = {
    b"w": "faster",
    b"\x1b[A": "faster",
    b"s": "slower",
    b"\x1b[B": "slower",
    b"a": "left",
    b"\x1b[D": "left",
    b"d": "right",
    b"\x1b[C": "right",
    b" ": "stop",
    b"+": "bigger",
    b"=": "bigger",
    b"-": "smaller",
    b"q": "quit",
    b"\x1b": "quit",
    b"\x03": "quit",  # Ctrl-C in raw mode
}


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "jog",
        help="drive the robot with the keyboard (w/a/s/d or arrows, space stops, q quits)",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument(
        "--speed-step", type=positive, default=0.05, metavar="M_S", help="speed step (0.05 m/s)"
    )
    p.add_argument(
        "--turn-step", type=positive, default=0.25, metavar="RAD_S", help="turn step (0.25 rad/s)"
    )
    p.add_argument(
        "--period",
        type=positive,
        default=0.1,
        metavar="S",
        help="repeat the TWIST every S seconds (0.1; must stay below the robot's twist_timeout)",
    )
    p.set_defaults(func=main)


@dataclass
class Jog:
    """The commanded twist and its steps; `key` applies one action, within the robot's limits."""

    v_max: float
    w_max: float
    v_step: float
    w_step: float
    v: float = 0.0
    w: float = 0.0

    def key(self, action: str) -> None:
        if action == "faster":
            self.v += self.v_step
        elif action == "slower":
            self.v -= self.v_step
        elif action == "left":
            self.w += self.w_step
        elif action == "right":
            self.w -= self.w_step
        elif action == "stop":
            self.v = self.w = 0.0
        elif action == "bigger":
            self.v_step, self.w_step = self.v_step * 2, self.w_step * 2
        elif action == "smaller":
            self.v_step, self.w_step = self.v_step / 2, self.w_step / 2
        self.v = round(min(max(self.v, -self.v_max), self.v_max), 4)
        self.w = round(min(max(self.w, -self.w_max), self.w_max), 4)


def split_keys(data: bytes) -> list[str]:
    """Actions of the bytes read from the keyboard (unknown keys are ignored)."""
    out = []
    i = 0
    while i < len(data):
        for n in (3, 1):
            if data[i : i + n] in KEYS and (n == 3 or data[i : i + 3] not in KEYS):
                out.append(KEYS[data[i : i + n]])
                i += n
                break
        else:
            i += 1
    return out


@contextlib.contextmanager
def raw_keys(stream: TextIO) -> Iterator[int]:
    """stdin's descriptor in cbreak mode (no echo, no line buffering) when it is a terminal."""
    fd = stream.fileno()
    if not os.isatty(fd):
        yield fd
        return
    old = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        yield fd
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)


def status_line(j: Jog, t: Message | None, diag: Message | None) -> str:
    """The command, the wheels (measured, from TELEMETRY_DIAG), the pose and the state."""
    cmd = f"cmd v {j.v:+.2f} m/s w {j.w:+.2f} rad/s (steps {j.v_step:g}, {j.w_step:g})"
    if t is None:
        return cmd + " | no telemetry yet"
    state = enum_name("SafetyState", int(t["state"]))
    wheels = (
        f" | wheels {diag['v_meas_l_mm_s'] / 1000:+.2f} {diag['v_meas_r_mm_s'] / 1000:+.2f} m/s"
        if diag is not None
        else ""
    )
    return (
        f"{cmd}{wheels} | pose {t['x_mm'] / 1000:+.2f} {t['y_mm'] / 1000:+.2f} m "
        f"{math.degrees(t['theta_mrad'] / 1000):+.0f} deg | {state}"
    )


def limit(conn: Connection, name: str) -> float:
    v = to_physical(lookup(name), int(conn.param_get(lookup(name).id)["value"]))
    assert isinstance(v, float)
    return v


def main(args: argparse.Namespace) -> int:
    out = sys.stderr
    with connected(args) as conn:
        try:
            jog = Jog(
                limit(conn, "v_max"), limit(conn, "omega_max"), args.speed_step, args.turn_step
            )
            conn.command("ARM")
        except (CommandRefused, LinkError) as exc:
            raise CliError(str(exc)) from None
        print(
            "fuzzydrive: armed. w/s or Up/Down: speed, a/d or Left/Right: turn, space: stop, "
            "+/-: steps, q or Esc: disarm and quit",
            file=out,
        )
        tty_out = out.isatty()
        last: Message | None = None
        diag: Message | None = None
        reason = "quit"
        try:
            with raw_keys(sys.stdin) as fd:
                next_send = 0.0
                next_draw = 0.0
                while True:
                    ready, _, _ = select.select([fd], [], [], 0.02)
                    if ready:
                        data = os.read(fd, 64)
                        if not data:  # end of input (a script's pipe): stop and quit
                            reason = "end of input"
                            break
                        actions = split_keys(data)
                        if "quit" in actions:
                            break
                        for a in actions:
                            jog.key(a)
                        next_send = 0.0  # a key press goes out at once
                    now = time.monotonic()
                    if now >= next_send:
                        conn.command(
                            "TWIST",
                            v_mm_s=round(jog.v * 1000),
                            omega_mrad_s=round(jog.w * 1000),
                        )
                        next_send = now + args.period
                    for m in conn.poll(0.0):
                        if m.name == "TELEMETRY":
                            last = m
                        elif m.name == "TELEMETRY_DIAG":
                            diag = m
                    if now >= next_draw:
                        line = status_line(jog, last, diag)
                        print(
                            f"\r{line}\x1b[K" if tty_out else line,
                            end="" if tty_out else "\n",
                            file=out,
                            flush=True,
                        )
                        next_draw = now + (0.1 if tty_out else 1.0)
        except KeyboardInterrupt:
            reason = "interrupted"
        except LinkError as exc:
            raise CliError(str(exc)) from None
        finally:
            with contextlib.suppress(LinkError):
                conn.command("DISARM")
            print(f"\nfuzzydrive: {reason}; disarmed", file=out)
    return 0
