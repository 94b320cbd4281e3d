"""`fuzzydrive identify`: each wheel's motor from open-loop steps, written as a robot file.

Each wheel is stepped from standstill to several duties (MOTOR_TEST), one at a time, and its
encoder is read at 50 Hz; `fuzzydrive.identification` fits the gain, time constant, Coulomb
friction and breakaway voltage (docs/simulator.md has the model). The geometry comes from the
robot's parameters and the supply from ``supply_voltage``, the bridge drop from the driver the
firmware was built for. Then ``fuzzydrive sim --robot FILE`` and ``fuzzydrive tune --robot
FILE`` work on this robot instead of the paper's. Wheels off the ground: the model has no load.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from fuzzydrive.argtypes import cannot_write_text
from fuzzydrive.cliutil import add_json, add_port, connected, formatter, print_json
from fuzzydrive.errors import CliError
from fuzzydrive.identification import MotorFit, StepResponse, fit_motor, robot_file_text
from fuzzydrive.tools.bringup import DRIVER_DROP_V, BringupError, Session, session, wait_for_enter

EPILOG = """\
examples:
  fuzzydrive identify --port /dev/ttyACM0 -o myrobot.toml
  fuzzydrive sim --robot myrobot.toml --link /tmp/myrobot     # the simulator of your robot
  fuzzydrive tune --robot myrobot.toml -o params/myrobot/     # gains tuned for it
"""

DUTIES = (15, 25, 35, 45, 60, 80, 110, 140, 180, 220)


def _duties(text: str) -> list[int]:
    try:
        vals = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected duties like 20,40,80: {text!r}") from None
    if len(vals) < 3 or not all(1 <= v <= 255 for v in vals):
        raise argparse.ArgumentTypeError("three or more duties in 1..255")
    return sorted(set(vals))


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "identify",
        help="fit each wheel's motor from open-loop steps; write a robot file for the simulator",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument("-o", "--output", type=Path, required=True, metavar="ROBOT.toml")
    p.add_argument("--name", default="identified", help="the robot's name in the file")
    p.add_argument(
        "--duties",
        type=_duties,
        default=list(DUTIES),
        metavar="D,D,...",
        help="step duties, low ones included to find the dead-band (default "
        + ",".join(map(str, DUTIES))
        + ")",
    )
    p.add_argument("--yes", action="store_true", help="no prompts (scripts, the simulator)")
    add_json(p, "the fits")
    p.set_defaults(func=main)


def _steps(s: Session, wheel: str, duties: list[int], radius_m: float) -> list[StepResponse]:
    steps = []
    for duty in duties:
        s.motor_test(0, 0, 0.6)  # to standstill
        rec = s.motor_test(duty if wheel == "left" else 0, duty if wheel == "right" else 0, 1.0)
        t, vl, vr = rec.wheel_speeds()
        v = vl if wheel == "left" else vr
        if len(v) < 5:
            raise BringupError("too few TELEMETRY_DIAG frames: is the link dropping them?")
        # wheel angle from the measured speed (counts per tick, so the sum is the counts)
        dt = np.diff(t, prepend=t[0] - 0.02)
        angle = np.cumsum(v * dt) / radius_m
        steps.append(StepResponse(duty, t + dt[0], angle))
    return steps


def main(args: argparse.Namespace) -> int:
    out = sys.stderr
    try:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        with open(args.output, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise CliError(cannot_write_text(args.output, exc)) from None
    fits: dict[str, MotorFit] = {}
    with connected(args) as conn, session(conn, out) as s:
        wait_for_enter("Lift the wheels off the ground.", args.yes)
        s.borrow("diag_divider", 1)
        s.borrow("stall_duty", 0)  # the low steps do not turn the wheel on purpose
        diam = float(s.get("wheel_diameter"))
        supply = float(s.get("supply_voltage"))
        driver = s.driver()
        v_full = supply - DRIVER_DROP_V[driver]
        for wheel in ("left", "right"):
            print(f"fuzzydrive: {wheel} wheel: {len(args.duties)} steps", file=out)
            fits[wheel] = fit_motor(_steps(s, wheel, args.duties, diam / 2), v_full)
        wheelbase_mm = float(s.get("wheelbase")) * 1000
        cpr = int(s.get("encoder_cpr"))
    text = robot_file_text(
        fits["left"], fits["right"], name=args.name, supply_v=supply, driver=driver,
        drop_v=DRIVER_DROP_V[driver], diameter_mm=diam * 1000, wheelbase_mm=wheelbase_mm,
        counts_per_rev=cpr, source=f"the robot on {conn.url}",
    )  # fmt: skip
    try:
        args.output.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CliError(cannot_write_text(args.output, exc)) from None
    for wheel, f in fits.items():
        print(
            f"  {wheel}: {f.k_rad_s_v:.3f} rad/s per V, time constant {1000 * f.tau_s:.0f} ms, "
            f"Coulomb {f.coulomb_v:.2f} V, turns from duty {f.deadband_duty}, no load "
            f"{f.no_load_rpm_at:.0f} RPM at {v_full:.1f} V",
            file=out,
        )
    print(f"fuzzydrive: wrote {args.output}", file=out)
    if args.json:
        print_json({w: {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                        for k, v in vars(f).items()} for w, f in fits.items()})  # fmt: skip
    return 0
