"""`fuzzydrive disarm` and `fuzzydrive estop`: stop the robot in one command.

DISARM ends any trajectory and turns the motors off; the robot can be armed again. ESTOP does
the same from any state and latches: the robot refuses ARM until CLEAR_FAULT
(`fuzzydrive estop --clear`). Both are repeated until the robot answers, as every command.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from fuzzydrive.client import CommandRefused, LinkError
from fuzzydrive.cliutil import add_port, connected, enum_name, formatter
from fuzzydrive.errors import CliError

EPILOG = """\
examples:
  fuzzydrive disarm --port /dev/ttyACM0
  fuzzydrive estop --port /dev/ttyACM0            # latches: ARM refused until cleared
  fuzzydrive estop --clear --port /dev/ttyACM0    # CLEAR_FAULT: back to disarmed
"""


def add_parser(sub: Any) -> None:
    d = sub.add_parser(
        "disarm",
        help="disarm the robot now (motors off, trajectory ended)",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(d)
    d.set_defaults(func=main, stop="DISARM")
    e = sub.add_parser(
        "estop",
        help="emergency stop (latched until `estop --clear`)",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(e)
    e.add_argument(
        "--clear",
        action="store_true",
        help="clear an e-stop or fault instead (CLEAR_FAULT: the robot is disarmed again)",
    )
    e.set_defaults(func=main, stop="ESTOP")


def main(args: argparse.Namespace) -> int:
    name = "CLEAR_FAULT" if getattr(args, "clear", False) else args.stop
    done = {"DISARM": "disarmed", "ESTOP": "e-stopped", "CLEAR_FAULT": "fault cleared"}[name]
    with connected(args) as conn:
        try:
            try:
                conn.command(name)
            except CommandRefused as exc:
                if exc.code_name != "bad_state":
                    raise CliError(str(exc)) from None
                # DISARM in estop/fault (the motors are off already), CLEAR_FAULT with no fault
                done = "nothing to do" if name == "CLEAR_FAULT" else "motors already off"
            state = enum_name("SafetyState", int(conn.status()["state"]))
        except LinkError as exc:
            raise CliError(f"{name}: {exc}") from None
    hint = "; `fuzzydrive estop --clear` to clear it" if state in ("estop", "fault") else ""
    print(f"fuzzydrive: {done}; state {state}{hint}", file=sys.stderr)
    return 0
