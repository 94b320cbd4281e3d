"""The ``fuzzydrive sim`` subcommand: the simulated robot on a pseudo-terminal."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import cannot_write_text, int_at_least
from fuzzydrive_sim.camera import PoseFeedback, parse_pose_feedback
from fuzzydrive_sim.pacing import parse_speed
from fuzzydrive_sim.plant import PRESETS
from fuzzydrive_sim.robot import build_robot
from fuzzydrive_sim.robotfile import RobotFileError
from fuzzydrive_sim.server import PtyServer, serve_forever

_EPILOG = "disturbance presets:\n" + "\n".join(
    f"  {name:8s} {desc}" for name, (desc, _) in PRESETS.items()
)


def _speed(text: str) -> float:
    try:
        return parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _pose_feedback(text: str) -> PoseFeedback:
    try:
        return parse_pose_feedback(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """The simulated robot's options, shared by ``sim`` and ``simavr``: --robot,
    --disturbance, --seed, --set (what `build_robot` and `build_pil_robot` take)."""
    p.add_argument(
        "--robot",
        metavar="FILE",
        help="robot file (TOML; default: the paper's robot, sim/robots/default.toml)",
    )
    p.add_argument(
        "--disturbance",
        choices=list(PRESETS),
        help="disturbance preset applied over the robot file (default: the file's own values)",
    )
    p.add_argument("--seed", type=int_at_least(0), default=0, help="random seed (default 0)")
    p.add_argument(
        "--pose-feedback",
        type=_pose_feedback,
        default=None,
        metavar="HZ,NOISE_M,LATENCY_S[,JITTER_S]",
        help="an overhead camera sending POSE_FIX frames from the ground truth, e.g. "
        "10,0.005,0.075 (10 Hz, 5 mm noise, 75 +- 25 ms latency); the robot fuses them with "
        "its pose_gain parameter (0 by default: set it)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one robot parameter (repeatable), e.g. wheels.diameter_error_left=0.01",
    )


def configure(p: argparse.ArgumentParser) -> None:
    """Add the ``sim`` options to a parser (and ``func``)."""
    add_robot_options(p)
    p.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        metavar="1|max|X",
        help="1 = real time (default); max = as fast as the reader consumes; X = X times real time",
    )
    p.add_argument("--link", type=Path, metavar="PATH", help="also make PATH a symlink to the port")
    p.set_defaults(func=run)


def add_parser(subparsers: Any) -> None:
    """Register ``sim`` on the ``fuzzydrive`` parser's subparsers (sets ``func``)."""
    p = subparsers.add_parser(
        "sim",
        help="run the simulated robot on a virtual serial port",
        description="Run the simulated robot (the firmware's own control core against a plant "
        "model) on a pseudo-terminal. Prints the port path on stdout, then serves until "
        "Ctrl-C or SIGTERM. Any host tool can use the path as its --port. The same robot is "
        "available in-process as the pyserial URL sim://?seed=N&speed=max&... .",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    configure(p)


def run(args: argparse.Namespace) -> int:
    """Start the server from parsed arguments; the exit status."""

    try:
        robot = build_robot(
            robot=args.robot,
            disturbance=args.disturbance,
            seed=args.seed,
            overrides=args.set,
            pose_feedback=args.pose_feedback,
        )
    except RobotFileError as exc:
        print(f"fuzzydrive sim: error: {exc}", file=sys.stderr)
        return 2
    try:
        server = PtyServer(robot, speed=args.speed, link=args.link)
    except OSError as exc:
        print(f"fuzzydrive sim: error: {cannot_write_text(args.link, exc)}", file=sys.stderr)
        return 2
    return serve_forever(server)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m fuzzydrive_sim.cli`` (the same as ``fuzzydrive sim``)."""
    p = argparse.ArgumentParser(
        prog="fuzzydrive sim",
        description="Run the simulated robot on a pseudo-terminal.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    configure(p)
    args = p.parse_args(argv)
    result: int = args.func(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
