"""The ``fuzzydrive ui`` command: bind, open the robot, serve until Ctrl-C, disarm."""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import socket
import sys
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import positive
from fuzzydrive.client import LinkError, PortError
from fuzzydrive.cliutil import add_port, formatter
from fuzzydrive.errors import CliError
from fuzzydrive.ui import fields
from fuzzydrive.ui.bridge import Bridge

DEFAULT_LISTEN = "127.0.0.1:8050"

EPILOG = """\
examples:
  fuzzydrive ui --port /dev/ttyACM0                     # http://127.0.0.1:8050/
  fuzzydrive ui --port 'sim://?seed=1'                  # the simulator in-process
  fuzzydrive sim --link /tmp/fdsim &  fuzzydrive ui --port /tmp/fdsim --listen 127.0.0.1:0
  fuzzydrive ui --port /dev/ttyACM0 --listen 0.0.0.0:8050   # reachable from the network

The page shows the live telemetry (path, errors, wheel speeds, PWM, gains, loop time), arms,
disarms and e-stops the robot (Esc), starts trajectories, edits the parameters and records
CSV logs (the format of `fuzzydrive log`). One page commands at a time; the others are
read-only (each can still e-stop). When the commanding page closes or loses its connection for
more than 2 s the robot is disarmed. Ctrl-C stops the server and disarms the robot.
"""


def parse_listen(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv6 as ``[ADDR]:PORT``) -> (host, port); port 0 = any free port.

    Raises
    ------
    CliError
        Not HOST:PORT, a port outside 0..65535, or not an IP address.
    """
    host, sep, port_text = text.rpartition(":")
    if not sep or not host or not port_text:
        raise CliError(f"--listen {text!r}: expected HOST:PORT, e.g. {DEFAULT_LISTEN}")
    host = host.removeprefix("[").removesuffix("]")
    try:
        port = int(port_text)
    except ValueError:
        raise CliError(f"--listen {text!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise CliError(f"--listen {text!r}: port must be 0..65535")
    if host == "localhost":
        host = "127.0.0.1"
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise CliError(
            f"--listen {text!r}: {host!r} is not an IP address (127.0.0.1 for this machine "
            "only, 0.0.0.0 for every network interface)"
        ) from None
    return host, port


def bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
        sock.listen(128)
    except OSError as exc:
        sock.close()
        raise CliError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.setblocking(False)
    return sock


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "ui",
        help="a ground station in the browser: live plots, arm/e-stop, parameters, logs",
        description="Serve a local web page that shows the robot's telemetry live and commands "
        "it (arm, disarm, e-stop, modes, trajectories, parameters, EEPROM, CSV recording). "
        "Prints the page's URL.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument(
        "--listen",
        default=DEFAULT_LISTEN,
        metavar="HOST:PORT",
        help=f"address of the web server (default {DEFAULT_LISTEN}: this machine only; "
        "0.0.0.0:PORT lets every machine on the network command the robot; port 0 = any free)",
    )
    p.add_argument(
        "--log-dir",
        type=Path,
        default=Path("ui-logs"),
        metavar="DIR",
        help="where recordings are written (default ./ui-logs)",
    )
    p.add_argument(
        "--grace",
        type=positive,
        default=None,
        metavar="S",
        help="seconds the commanding page may be gone before the robot is disarmed (default 2)",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    # aiohttp only when the station is served (it costs a third of a second at start-up), but
    # before the port opens
    from fuzzydrive.ui.server import GRACE_S, Station, serve  # noqa: PLC0415

    err = sys.stderr
    problems = fields.check()
    if problems:
        raise CliError(
            "the ground station's field table (fuzzydrive/ui/fields.py) names what the protocol "
            "definition lacks: " + "; ".join(problems)
        )
    grace = GRACE_S if args.grace is None else args.grace
    if not 0 < grace <= 60:
        raise CliError("--grace must be > 0 and <= 60 s")
    host, port = parse_listen(args.listen)
    sock = bind(host, port)
    bridge = Bridge(args.port, args.log_dir, hello_timeout=args.hello_timeout, err=err)
    try:
        try:
            bridge.open()
        except (LinkError, PortError) as exc:
            raise CliError(str(exc)) from None
        bridge.start()
        bound = sock.getsockname()
        shown = f"[{bound[0]}]" if ":" in bound[0] else bound[0]
        url = f"http://{shown}:{bound[1]}/"
        print(url, flush=True)
        where = "" if ipaddress.ip_address(host).is_loopback else " (reachable from the network)"
        print(
            f"fuzzydrive ui: serving {url}{where} for the robot on {bridge.conn.url}; "
            "Ctrl-C to stop (disarms the robot)",
            file=err,
            flush=True,
        )
        try:
            asyncio.run(serve(Station(bridge, err=err, grace_s=grace), sock))
        except KeyboardInterrupt:
            # cli.main prints "interrupted" / "terminated"; the robot is disarmed below
            raise
    finally:
        bridge.stop(disarm=True)
        sock.close()
    return 0
