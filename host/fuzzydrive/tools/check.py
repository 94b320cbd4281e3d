"""`fuzzydrive check`: a guided first run of a new robot — wiring, dead-band, top speed, counts.

Each motor output is driven alone, each way, at a low duty for a moment (MOTOR_TEST, open
loop), and the encoders are read. What turned is seen by the user (asked) or, in the simulator,
by its ground truth; what counted is in the telemetry. From that it says which of the wiring
parameters fixes each mistake (motors_swapped, motor_left/right_reversed, encoders_swapped,
encoder_left/right_reversed), or that an encoder is dead (no parameter fixes that), then finds
each wheel's dead-band (the lowest duty that turns it; ff_deadband) and the no-load top speed,
and checks encoder_cpr against one wheel turn. ``--apply`` sets and saves what it found.
During the check the wiring parameters are held at 0 (so it sees the raw wiring) and the stall
fault is off; both are put back (or replaced, with ``--apply``) at the end; the robot is
disarmed on every exit.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from fuzzydrive.argtypes import positive
from fuzzydrive.calibration import believed_wheel_travel
from fuzzydrive.cliutil import add_json, add_port, connected, formatter, print_json
from fuzzydrive.errors import CliError
from fuzzydrive.tools.bringup import BringupError, Recording, Session, ask, session, wait_for_enter

EPILOG = """\
examples:
  fuzzydrive check --port /dev/ttyACM0                # asks what it needs to know
  fuzzydrive check --port /dev/ttyACM0 --apply        # ... and sets and saves the fixes
  fuzzydrive check --port 'sim://?speed=max&set=wiring.motor_left_reversed=true' --yes --json
"""

WIRING = (
    "motors_swapped",
    "motor_left_reversed",
    "motor_right_reversed",
    "encoders_swapped",
    "encoder_left_reversed",
    "encoder_right_reversed",
)
#: A wheel below this speed [m/s] did not turn (about 3 counts in a 0.6 s test at 360 counts a
#: turn of an 85 mm wheel).
MOVING_M_S = 0.01
TURNS = {"lf": ("left", 1), "lb": ("left", -1), "rf": ("right", 1), "rb": ("right", -1)}


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "check",
        help="guided first run: motor and encoder wiring, dead-band, top speed, counts/rev",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument("--yes", action="store_true", help="ask nothing (scripts, the simulator)")
    p.add_argument("--apply", action="store_true", help="set and save (EEPROM) what it found")
    p.add_argument(
        "--duty", type=int, default=90, metavar="D", help="duty of the wiring tests (90 of 255)"
    )
    p.add_argument(
        "--time", type=positive, default=0.6, metavar="S", help="length of each test (0.6 s)"
    )
    add_json(p, "the findings")
    p.set_defaults(func=main)


@dataclass
class Finding:
    what: str  # one line for the user
    fix: dict[str, Any] = field(default_factory=dict)  # parameter -> value that fixes it


@dataclass
class Report:
    findings: list[Finding] = field(default_factory=list)
    deadband_duty: dict[str, int] = field(default_factory=dict)
    top_speed_m_s: dict[str, float] = field(default_factory=dict)
    top_speed_rpm: dict[str, float] = field(default_factory=dict)
    counts_per_rev: int | None = None
    wiring: dict[str, int] = field(default_factory=dict)  # what the raw wiring needs
    handled: list[str] = field(default_factory=list)  # mistakes the parameters put right

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _mean_speeds(rec: Recording) -> tuple[float, float]:
    """Mean measured speed of the two encoder inputs over the second half of a test [m/s]."""
    _t, vl, vr = rec.wheel_speeds()
    if len(vl) < 4:
        return 0.0, 0.0
    half = len(vl) // 2
    return float(np.mean(vl[half:])), float(np.mean(vr[half:]))


def _observed_by_truth(rec: Recording) -> str:
    """Which wheel turned which way, from the simulator's true pose: pivoting on the other
    wheel, the left wheel forward turns the robot right and moves it forward."""
    a, b = rec.truth_pose(0), rec.truth_pose(-1)
    assert a is not None and b is not None
    dth = math.remainder(b[2] - a[2], 2 * math.pi)
    fwd = (b[0] - a[0]) * math.cos(a[2]) + (b[1] - a[1]) * math.sin(a[2])
    if abs(dth) < 0.02 and abs(fwd) < 0.003:
        return "none"
    if fwd >= 0:
        return "lf" if dth < 0 else "rf"
    return "lb" if dth > 0 else "rb"


def _observe(s: Session, rec: Recording, output: str, sign: int, yes: bool) -> str | None:
    if s.has_truth and rec.truth:
        return _observed_by_truth(rec)
    if yes:
        return None  # nobody to ask: the encoders alone cannot tell motors from encoders

    def parse(text: str) -> str:
        if text not in (*TURNS, "none"):
            raise ValueError("answer lf, lb, rf, rb or none")
        return text

    way = "forward" if sign > 0 else "backward"
    return str(
        ask(
            f"The {output} output was driven {way}: which wheel turned, which way? "
            "[lf = left forward, lb = left backward, rf, rb, none]",
            parse,
        )
    )


def diagnose(
    observed: dict[tuple[str, int], str | None], counted: dict[tuple[str, int], tuple[float, float]]
) -> tuple[list[Finding], dict[str, int]]:
    """Findings and the wiring parameters that make the robot right, from what turned
    (``observed``: per (output, sign) 'lf'/'lb'/'rf'/'rb'/'none' or None = unknown) and what
    the two encoder inputs measured (``counted``: (input left, input right) [m/s])."""
    findings: list[Finding] = []
    wiring = dict.fromkeys(WIRING, 0)
    wheel_of: dict[str, str] = {}  # output -> the physical wheel it turns
    for output in ("left", "right"):
        seen = observed[(output, 1)]
        if seen is None:
            wheel_of[output] = output  # unknown: taken as wired right
            continue
        if seen == "none":
            vin = counted[(output, 1)]
            findings.append(
                Finding(
                    f"the {output} motor output turned no wheel"
                    + (" (yet an encoder counted)" if max(map(abs, vin)) > MOVING_M_S else "")
                    + ": check the motor's wires and the driver's supply, or raise --duty"
                )
            )
            continue
        wheel, way = TURNS[seen]
        wheel_of[output] = wheel
        if way < 0:
            wiring[f"motor_{wheel}_reversed"] = 1
            findings.append(
                Finding(
                    f"the {wheel} motor turns backwards for a forward duty",
                    {f"motor_{wheel}_reversed": 1},
                )
            )
    if wheel_of.get("left") == "right" and wheel_of.get("right") == "left":
        wiring["motors_swapped"] = 1
        findings.insert(
            0,
            Finding(
                "the motor outputs are swapped (left drives the right wheel)", {"motors_swapped": 1}
            ),
        )
    elif len(wheel_of) == 2 and wheel_of["left"] == wheel_of["right"]:
        findings.append(
            Finding(f"both outputs turn the {wheel_of['left']} wheel: check the wiring")
        )
    # Encoders: for each physical wheel driven forward, which input counted and how.
    input_of: dict[str, int] = {}
    for output, wheel in wheel_of.items():
        seen = observed[(output, 1)]
        way = TURNS[seen][1] if seen in TURNS else 1
        vin = counted[(output, 1)]
        k = int(np.argmax(np.abs(vin)))
        if abs(vin[k]) < MOVING_M_S:
            findings.append(
                Finding(
                    f"the {wheel} wheel's encoder gives no counts: check its wires and supply "
                    "(no parameter fixes this)"
                )
            )
            continue
        input_of[wheel] = k
        if vin[k] * way < 0:  # counts down while the wheel turns forward
            wiring[f"encoder_{wheel}_reversed"] = 1
            findings.append(
                Finding(
                    f"the {wheel} wheel's encoder counts down going forward",
                    {f"encoder_{wheel}_reversed": 1},
                )
            )
    if input_of.get("left") == 1 or input_of.get("right") == 0:
        wiring["encoders_swapped"] = 1
        findings.insert(
            0,
            Finding(
                "the encoder inputs are swapped (left counts the right wheel)",
                {"encoders_swapped": 1},
            ),
        )
    return findings, wiring


def main(args: argparse.Namespace) -> int:
    if not 1 <= args.duty <= 255:
        raise CliError("--duty must be 1..255")
    out = sys.stderr
    report = Report()
    with connected(args) as conn, session(conn, out) as s:
        report = run_check(s, args)
    for f in report.findings:
        fix = ", ".join(f"{k} = {v}" for k, v in f.fix.items())
        print(f"  - {f.what}" + (f"  (fix: {fix})" if fix else ""), file=out)
    for what in report.handled:
        print(f"  - {what}: put right by its parameter", file=out)
    if not report.findings:
        print(
            "  wiring: correct" + (" (with the parameters above)" if report.handled else ""),
            file=out,
        )
    for wheel in ("left", "right"):
        if wheel in report.deadband_duty:
            print(
                f"  {wheel}: turns from duty {report.deadband_duty[wheel]}; top speed "
                f"{report.top_speed_m_s.get(wheel, math.nan):.3f} m/s "
                f"({report.top_speed_rpm.get(wheel, math.nan):.0f} RPM)",
                file=out,
            )
    if args.apply:
        print("fuzzydrive: fixes set and saved to EEPROM", file=out)
    elif any(f.fix for f in report.findings):
        print("fuzzydrive: `fuzzydrive check --apply` sets and saves the fixes", file=out)
    if args.json:
        print_json(report.as_dict())
    return 0 if not report.findings else 1


def run_check(s: Session, args: argparse.Namespace) -> Report:
    wait_for_enter("Lift the wheels off the ground (the robot may turn by itself).", args.yes)
    current = {name: s.get_wire(name) for name in WIRING}
    for name in WIRING:
        s.borrow(name, 0)  # see the raw wiring
    s.borrow("diag_divider", 1)
    s.borrow("stall_duty", 0)  # the check watches the counts itself
    s.conn.command("ARM")
    observed: dict[tuple[str, int], str | None] = {}
    counted: dict[tuple[str, int], tuple[float, float]] = {}
    for output in ("left", "right"):
        for sign in (1, -1):
            duty = sign * args.duty
            rec = s.motor_test(duty if output == "left" else 0, duty if output == "right" else 0,
                               args.time)  # fmt: skip
            counted[(output, sign)] = _mean_speeds(rec)
            observed[(output, sign)] = _observe(s, rec, output, sign, args.yes)
    raw, wiring = diagnose(observed, counted)
    # what the robot's wiring parameters already put right is not a finding any more
    findings = [f for f in raw if not f.fix or any(current[k] != v for k, v in f.fix.items())]
    handled = [f.what for f in raw if f not in findings]
    findings += [
        Finding(f"{name} is set but the wiring does not need it", {name: 0})
        for name in WIRING
        if current[name] and not wiring[name]
    ]
    report = Report(findings=findings, wiring=wiring, handled=handled)
    for name, value in wiring.items():  # from here on the robot is wired right
        s.set(name, value)
    dead = [f.what for f in findings if not f.fix and "encoder gives no counts" in f.what]
    wheels = [w for w in ("left", "right") if not any(f"the {w} wheel's" in d for d in dead)]
    diam = float(s.get("wheel_diameter"))
    pwm_limit = int(s.get("pwm_limit"))
    for wheel in wheels:
        report.deadband_duty[wheel] = _deadband(s, wheel, args.time / 2)
    if wheels:
        rec = s.motor_test(pwm_limit if "left" in wheels else 0,
                           pwm_limit if "right" in wheels else 0, 1.0)  # fmt: skip
        vl, vr = _mean_speeds(rec)
        for wheel, v in (("left", vl), ("right", vr)):
            if wheel in wheels:
                report.top_speed_m_s[wheel] = round(v, 4)
                report.top_speed_rpm[wheel] = round(v / (math.pi * diam) * 60, 1)
        cpr = _counts_per_rev(s, rec, args.yes)
        if cpr is not None:
            report.counts_per_rev = cpr
            configured = int(s.get("encoder_cpr"))
            if abs(cpr - configured) > 0.1 * configured:
                report.findings.append(
                    Finding(
                        f"the encoders count about {cpr} a wheel turn, encoder_cpr is {configured}",
                        {"encoder_cpr": cpr},
                    )
                )
    if args.apply:
        s.conn.command("DISARM")
        for f in report.findings:
            for name, value in f.fix.items():
                s.set(name, value)
        if report.deadband_duty:
            s.set("ff_deadband", max(report.deadband_duty.values()))
        s.restore_except((*WIRING, "encoder_cpr", "ff_deadband"))
        s.conn.command("PARAM_SAVE", timeout=2.0)
    return report


def _deadband(s: Session, wheel: str, seconds: float) -> int:
    """The lowest duty (steps of 5) that turns the wheel."""
    for duty in range(5, 256, 5):
        rec = s.motor_test(duty if wheel == "left" else 0, duty if wheel == "right" else 0, seconds)
        vl, vr = _mean_speeds(rec)
        if abs(vl if wheel == "left" else vr) > MOVING_M_S:
            return duty
    raise BringupError(f"the {wheel} wheel did not turn at any duty up to 255")


def _counts_per_rev(s: Session, rec: Recording, yes: bool) -> int | None:
    """Counts of one wheel turn: from the simulator's true travel against the odometry's, or
    from one turn of the left wheel by hand (asked)."""
    cpr = int(s.get("encoder_cpr"))
    if s.has_truth and rec.truth and len(rec.telemetry) > 1:
        a, b = rec.truth_pose(0), rec.truth_pose(-1)
        assert a is not None and b is not None
        odo = rec.odometry()
        d_odo = float(np.hypot(*(odo[-1, :2] - odo[0, :2])))
        d_true = math.hypot(b[0] - a[0], b[1] - a[1])
        return round(cpr * d_odo / d_true) if d_true > 0.05 else None
    if yes:
        return None
    s.conn.command("DISARM")
    before = s.recent_pose()
    ask("Mark the left tyre, turn the left wheel forward by hand exactly one turn, then press "
        "Enter.", lambda t: t)  # fmt: skip
    after = s.recent_pose()
    base_m = float(s.get("wheelbase")) * float(s.get("wheelbase_corr"))
    travel, _ = believed_wheel_travel(np.array([before, after]), base_m)
    diam = float(s.get("wheel_diameter"))
    s.conn.command("ARM")
    return round(cpr * float(travel[0]) / (math.pi * diam))
