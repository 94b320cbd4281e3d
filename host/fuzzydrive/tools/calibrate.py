"""`fuzzydrive calibrate straight|umbmark`: odometry calibration, measured on the floor.

*straight*: the robot drives a line of ``--length``; the distance it really went (you measure
it, or the simulator's ground truth) over the distance its odometry says is the mean wheel
scale: both ``wheel_corr_left`` and ``wheel_corr_right`` are multiplied by it.

*umbmark* (Borenstein & Feng's bidirectional square): ``--runs`` squares of side ``--side``
clockwise and as many counter-clockwise, with turns in place; after each you give the robot's
return position relative to where it started (or the simulator's ground truth). A model fit of
the logged odometry to those returns (`fuzzydrive.calibration.fit_umbmark`) gives the ratio of
the two wheel corrections and the wheelbase correction.

Both set the new parameters and save them to EEPROM (``--dry-run``: only print them), print
the return errors before and after (``--verify``: measured by running the test again), and
``--json`` prints the result as one JSON object.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

from fuzzydrive.argtypes import int_at_least, positive
from fuzzydrive.calibration import Corrections, SquareRun, fit_straight, fit_umbmark
from fuzzydrive.cliutil import add_json, add_port, connected, formatter, print_json
from fuzzydrive.session import TrajectorySpec
from fuzzydrive.tools.bringup import (
    BringupError,
    Recording,
    Session,
    ask,
    finite_numbers,
    session,
    wait_for_enter,
)

EPILOG = """\
examples:
  fuzzydrive calibrate straight --port /dev/ttyACM0 --length 2      # asks the distance
  fuzzydrive calibrate umbmark --port /dev/ttyACM0 --side 1 --runs 3
  fuzzydrive calibrate umbmark --port /tmp/robot --yes --verify --json   # simulator

The simulator's ground truth is used where the port publishes it (`fuzzydrive sim`, sim://);
the parameters persist in its EEPROM as on a robot. Calibrate `straight` first, then `umbmark`.
"""

CORRECTIONS = ("wheel_corr_left", "wheel_corr_right", "wheelbase_corr")


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "calibrate",
        help="odometry calibration: straight-line scale, UMBmark wheel and wheelbase corrections",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    ps = p.add_subparsers(dest="cal_cmd", metavar="TEST", required=True)
    for name, help_ in (
        ("straight", "drive a line, compare with the measured distance: the wheel scale"),
        ("umbmark", "squares both ways, the return positions: wheel ratio and wheelbase"),
    ):
        a = ps.add_parser(name, help=help_, description=__doc__, epilog=EPILOG,
                          formatter_class=formatter())  # fmt: skip
        add_port(a)
        a.add_argument("--speed", type=positive, default=0.2, metavar="M_S", help="0.2 m/s")
        a.add_argument("--yes", action="store_true", help="no prompts (the simulator)")
        a.add_argument("--dry-run", action="store_true", help="print the parameters, set nothing")
        add_json(a, "the result")
        a.set_defaults(func=main)
        if name == "straight":
            a.add_argument("--length", type=positive, default=2.0, metavar="M", help="2 m")
            a.add_argument(
                "--measured", type=positive, metavar="M", help="the true distance (else asked)"
            )
        else:
            a.add_argument("--side", type=positive, default=1.0, metavar="M", help="1 m")
            a.add_argument("--runs", type=int_at_least(1), default=3, help="per direction (3)")
            a.add_argument(
                "--verify", action="store_true", help="run the squares again after calibrating"
            )


def _line(length_m: float, speed: float) -> dict[str, int]:
    return TrajectorySpec("line", speed, length_m=length_m).wire_fields()


def _square(side_m: float, speed: float, ccw: bool) -> dict[str, int]:
    return TrajectorySpec(
        "square", speed, length_m=side_m, direction=1 if ccw else -1
    ).wire_fields()


def _limit_s(length_m: float, speed: float) -> float:
    return 2 * length_m / speed + 10


def main(args: argparse.Namespace) -> int:
    out = sys.stderr
    with connected(args) as conn, session(conn, out) as s:
        result = (straight if args.cal_cmd == "straight" else umbmark)(s, args)
    if args.json:
        print_json(result)
    return 0


def _apply(s: Session, new: dict[str, float], dry_run: bool) -> None:
    for name, value in new.items():
        print(f"  {name}: {float(s.get(name)):.6f} -> {value:.6f}", file=s.out)
    if dry_run:
        print("fuzzydrive: --dry-run: nothing set", file=s.out)
        return
    s.conn.command("DISARM")
    for name, value in new.items():
        s.set(name, round(value, 6))
    s.conn.command("PARAM_SAVE", timeout=2.0)
    print("fuzzydrive: set and saved to EEPROM", file=s.out)


def straight(s: Session, args: argparse.Namespace) -> dict[str, Any]:
    wait_for_enter(f"Put the robot where it can drive {args.length:g} m straight ahead.", args.yes)
    s.borrow("diag_divider", 0)  # the fast frame is all this needs
    s.conn.command("ARM")
    rec = s.trajectory(_line(args.length, args.speed), _limit_s(args.length, args.speed))
    s.conn.command("DISARM")
    odo = rec.odometry()
    believed = float(np.hypot(*(odo[-1, :2] - odo[0, :2])))
    if args.measured is not None:
        true = float(args.measured)
    elif s.has_truth and rec.truth:
        a, b = rec.truth_pose(0), rec.truth_pose(-1)
        assert a is not None and b is not None
        true = math.hypot(b[0] - a[0], b[1] - a[1])
    elif args.yes:
        raise BringupError("--yes on a robot: give the measured distance with --measured")
    else:
        true = float(ask(f"Distance travelled, measured on the floor [m] (odometry: "
                         f"{believed:.3f} m):", finite_numbers(1))[0])  # fmt: skip
    scale = fit_straight(believed, true)
    new = {name: float(s.get(name)) * scale for name in ("wheel_corr_left", "wheel_corr_right")}
    print(
        f"fuzzydrive: odometry {believed:.4f} m, true {true:.4f} m: scale {scale:.5f}", file=s.out
    )
    _apply(s, new, args.dry_run)
    return {"believed_m": believed, "true_m": true, "scale": scale, "new": new}


def _run_squares(s: Session, args: argparse.Namespace) -> list[SquareRun]:
    runs = []
    for ccw in (False, True):
        for k in range(args.runs):
            way = "counter-clockwise" if ccw else "clockwise"
            wait_for_enter(
                f"Square {k + 1} of {args.runs} {way}: put the robot on the start mark, facing "
                "along the first side.",
                args.yes,
            )
            s.conn.command("ARM")
            rec = s.trajectory(
                _square(args.side, args.speed, ccw), _limit_s(4 * args.side, args.speed)
            )
            s.conn.command("DISARM")
            runs.append(_square_run(s, rec, args.yes))
    return runs


def _square_run(s: Session, rec: Recording, yes: bool) -> SquareRun:
    odo = rec.odometry()
    if s.has_truth and rec.truth:
        a, b = rec.truth_pose(0), rec.truth_pose(-1)
        assert a is not None and b is not None
        return SquareRun(odo, a, b)
    if yes:
        raise BringupError("--yes on a robot: UMBmark needs the return positions (no --yes)")
    x, y = ask(
        "Return position [m], relative to the start mark: x forward along the first side, "
        "y to the left:",
        finite_numbers(2),
    )
    return SquareRun(odo, (0.0, 0.0, 0.0), (float(x), float(y), 0.0))


def _closing(runs: list[SquareRun]) -> list[float]:
    return [
        math.hypot(r.true_end[0] - r.true_start[0], r.true_end[1] - r.true_start[1]) for r in runs
    ]


def umbmark(s: Session, args: argparse.Namespace) -> dict[str, Any]:
    s.borrow("diag_divider", 0)
    base_m = float(s.get("wheelbase")) * float(s.get("wheelbase_corr"))
    runs = _run_squares(s, args)
    fit: Corrections = fit_umbmark(runs, base_m)
    old = [float(s.get(n)) for n in CORRECTIONS]
    new = dict(zip(CORRECTIONS, fit.apply(*old), strict=True))
    before = _closing(runs)
    print(
        f"fuzzydrive: return errors {', '.join(f'{100 * e:.1f}' for e in before)} cm; fit: "
        f"right/left {fit.e_right / fit.e_left:.5f}, wheelbase {fit.e_wheelbase:.5f}",
        file=s.out,
    )
    _apply(s, new, args.dry_run)
    result: dict[str, Any] = {
        "return_errors_before_m": before,
        "e_left": fit.e_left,
        "e_right": fit.e_right,
        "e_wheelbase": fit.e_wheelbase,
        "new": new,
    }
    if args.verify and not args.dry_run:
        after = _closing(_run_squares(s, args))
        result["return_errors_after_m"] = after
        print(
            f"fuzzydrive: after: return errors {', '.join(f'{100 * e:.1f}' for e in after)} cm "
            f"(worst {100 * max(before):.1f} -> {100 * max(after):.1f} cm)",
            file=s.out,
        )
    return result
