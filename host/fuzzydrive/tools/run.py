"""`fuzzydrive run`: one trajectory, logged — set the mode, arm, run, stop, always disarm."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from fuzzydrive.client import CommandRefused, Connection, LinkError, PortError, PortLost
from fuzzydrive.client.params import ParamError, lookup, read_param_file, to_physical
from fuzzydrive.cliutil import (
    add_json,
    add_port,
    cannot_write,
    finite,
    formatter,
    non_negative,
    positive,
    print_json,
)
from fuzzydrive.errors import CliError, Terminated
from fuzzydrive.experiment.metrics import log_metrics
from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive.session import (
    KEEPALIVE_S,
    LogWriteError,
    Recorder,
    TrajectoryError,
    TrajectorySpec,
    TrajectoryWatch,
    print_summary,
    record,
    safe_disarm,
)
from fuzzydrive.tools.param import apply_values

EPILOG = """\
examples:
  fuzzydrive run --port 'sim://?seed=1&speed=max' --trajectory circle --radius 0.5 \\
      --speed 0.2 --laps 1 --controller hybrid -o circle.csv
  fuzzydrive run --port /dev/ttyACM0 --trajectory line --length 2 --controller pid \\
      --params tuned.toml -o line.csv
  fuzzydrive run --port /tmp/fdsim --trajectory eight --radius 0.4 --duration 30 \\
      --controller flc --inner motor_flc -o eight.csv --json

The robot starts the trajectory from its current pose. The log is the same CSV as `fuzzydrive
log`. DISARM is sent on every exit: end of the trajectory, Ctrl-C, SIGTERM, any error. A port
that vanishes is waited for 5 s; a robot that restarts ends the run (it boots disarmed).
"""

#: How long a run waits for a vanished port to return before it gives up [s] (a USB adapter
#: re-enumerates and an Uno reboots within it; the robot is then disarmed and the run over).
PORT_RETURN_S = 5.0


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="run a trajectory and log it (arms, starts, stops, disarms)",
        description="Select the controller, optionally apply a parameter file, arm, run one "
        "reference trajectory generated on the robot, log it to CSV, stop and disarm.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument(
        "--trajectory",
        "-t",
        choices=["circle", "line", "eight"],
        required=True,
        help="reference: circle (--radius, --laps), line (--length), eight "
        "(two circles of --radius)",
    )
    p.add_argument(
        "--radius",
        type=positive,
        default=0.5,
        metavar="M",
        help="circle/eight radius [m] (default 0.5: the paper's 1 m circle)",
    )
    p.add_argument(
        "--length",
        type=non_negative,
        default=2.0,
        metavar="M",
        help="line length [m] (default 2.0, the paper's)",
    )
    p.add_argument(
        "--speed",
        type=positive,
        default=0.2,
        metavar="M/S",
        help="path speed [m/s] (default 0.2; the paper uses 0.1-0.5)",
    )
    p.add_argument(
        "--direction",
        choices=["ccw", "cw"],
        default="ccw",
        help="circle/eight direction (default ccw: to the left)",
    )
    p.add_argument(
        "--laps",
        type=int,
        default=1,
        metavar="N",
        help="circle/eight laps (default 1; 0 = until --duration)",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        metavar="S",
        help="stop after S seconds (robot time) even if the trajectory is not done",
    )
    p.add_argument(
        "--offset-x",
        type=finite,
        default=0.0,
        metavar="M",
        help="the path starts M metres ahead of the robot (default 0)",
    )
    p.add_argument(
        "--offset-y",
        type=finite,
        default=0.0,
        metavar="M",
        help="the path starts M metres to the robot's left (default 0; -0.22 puts the robot "
        "22 cm left of the path, the paper's initial error)",
    )
    p.add_argument(
        "--offset-heading",
        type=finite,
        default=0.0,
        metavar="DEG",
        help="the path's heading relative to the robot's, degrees (default 0)",
    )
    p.add_argument(
        "--controller",
        "-c",
        choices=["pid", "flc", "hybrid", "kanayama", "alg2"],
        default="hybrid",
        help="outer-loop controller (default hybrid)",
    )
    p.add_argument(
        "--inner",
        choices=["pi", "motor_flc"],
        default="pi",
        help="inner wheel-speed loop (default pi)",
    )
    p.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="parameter file applied before arming (see `fuzzydrive param dump`)",
    )
    p.add_argument(
        "--tail",
        type=non_negative,
        default=1.0,
        metavar="S",
        help="keep logging S seconds after the trajectory ends (default 1)",
    )
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="FILE.csv", help="CSV log to write"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    add_json(p, "the run's summary")
    p.set_defaults(func=main)


def trajectory_spec(args: argparse.Namespace) -> TrajectorySpec:
    """The run's trajectory from the options (checked: a `CliError` names the option)."""
    spec = TrajectorySpec(
        kind=args.trajectory,
        speed_m_s=args.speed,
        radius_m=args.radius,
        length_m=args.length,
        direction=1 if args.direction == "ccw" else -1,
        laps=args.laps,
        duration_s=args.duration,
        offset_x_m=args.offset_x,
        offset_y_m=args.offset_y,
        offset_heading_rad=math.radians(args.offset_heading),
    )
    try:
        spec.check()
    except TrajectoryError as exc:
        raise CliError(_option_error(exc)) from None
    if math.isinf(spec.nominal_duration_s):  # a run must end: by the path or by --duration
        what = "--length 0" if spec.kind == "line" else "--laps 0"
        raise CliError(f"{what} (unlimited) needs --duration")
    return spec


def trajectory_fields(args: argparse.Namespace) -> dict[str, int]:
    """START_TRAJECTORY's fields (wire units) for the options."""
    return trajectory_spec(args).wire_fields()


#: TrajectorySpec attribute -> its option (in the units of `USER_UNITS`).
_OPTIONS = {
    "speed_m_s": "--speed",
    "radius_m": "--radius",
    "length_m": "--length",
    "laps": "--laps",
    "duration_s": "--duration",
    "offset_x_m": "--offset-x",
    "offset_y_m": "--offset-y",
    "offset_heading_rad": "--offset-heading",
}


def _option_error(exc: TrajectoryError) -> str:
    """The error in the options' words: ``--speed allows -2..2 m/s`` for a range error."""
    if exc.attribute not in _OPTIONS:
        return str(exc)
    opt = _OPTIONS[exc.attribute]
    allowed = exc.allowed()
    if allowed is None:  # "speed must be > 0 [m/s]" -> "--speed must be > 0 [m/s]"
        return f"{opt} {str(exc).split(' ', 1)[1]}" if " " in str(exc) else str(exc)
    return f"trajectory out of range: {opt} allows {allowed}"


def check_limits(conn: Connection, args: argparse.Namespace) -> None:
    """Refuse (CliError) a path the robot's own limits cannot follow: ``--speed`` above
    ``v_max``, or a circle/eight whose turn rate ``speed / radius`` is above ``omega_max``.

    The limits are read from the robot, after ``--params`` was applied. Without this check the
    robot saturates at its limit and the run ends "done" far from the path.
    """
    v_max = to_physical(lookup("v_max"), int(conn.param_get(lookup("v_max").id)["value"]))
    w_max = to_physical(lookup("omega_max"), int(conn.param_get(lookup("omega_max").id)["value"]))
    assert isinstance(v_max, float) and isinstance(w_max, float)
    how = "lower it, or raise the robot's limit (`fuzzydrive param set {} VALUE`)"
    if args.speed > v_max:
        raise CliError(
            f"--speed {args.speed:g} m/s is above the robot's v_max {v_max:g} m/s: "
            + how.format("v_max")
        )
    if args.trajectory in ("circle", "eight") and args.speed / args.radius > w_max:
        raise CliError(
            f"--speed {args.speed:g} m/s on --radius {args.radius:g} m needs a turn rate of "
            f"{args.speed / args.radius:.3g} rad/s, above the robot's omega_max {w_max:g} rad/s: "
            + how.format("omega_max")
        )


def tracking_metrics(path: Path) -> dict[str, float | None] | str:
    """The run's tracking metrics from its log, or why there are none."""
    try:
        m = log_metrics(path)
    except (OSError, ValueError, KeyError) as exc:
        return f"no tracking figures ({exc})"
    if not m.get("duration_s"):
        return "no tracking figures (the log has no running trajectory)"
    return m


def tracking_line(m: dict[str, float | None], lost_frames: int) -> str:
    """One line on how the run tracked its path, for the end of `run`."""

    def finite(key: str) -> float | None:
        v = m.get(key)
        return None if v is None or not math.isfinite(v) else v

    def cm(key: str) -> str:
        v = finite(key)
        return "n/a" if v is None else f"{v:.1f} cm"

    settle = finite("odo_settling_time_s")
    settled = (
        "never settled within 5 cm"
        if settle is None
        else f"settled within 5 cm after {settle:.1f} s"
    )
    truth = f", against ground truth {cm('gt_avg_error_cm')}" if finite("gt_avg_error_cm") else ""
    return (
        f"tracking: average error {cm('odo_avg_error_cm')}, max {cm('odo_max_error_cm')}, "
        f"{settled}{truth}; lost frames {lost_frames}"
    )


#: How long `arm_and_start` keeps trying [s].
START_DEADLINE_S = 5.0


_RUNNING = int(DEFAULT.enums["TrajectoryState"]["RUNNING"])


def _trajectory_running(msg: Message) -> bool:
    """A TELEMETRY showing a trajectory running.

    Taken for the START's answer: a trajectory can run only while armed, and the tools start
    from a disarmed robot (each run ends with DISARM), so the one running is the one sent.
    """
    return msg.name == "TELEMETRY" and int(msg["traj_state"]) == _RUNNING


def arm_and_start(
    conn: Connection, fields: dict[str, int], command: str = "START_TRAJECTORY"
) -> None:
    """ARM, then ``command`` (START_TRAJECTORY, MOTOR_TEST); again from ARM if the robot
    disarmed in between.

    On a link that loses frames, or a simulator that runs ahead of its reader, the robot's
    host_timeout can disarm it between the two commands (its NACK is then not_armed): nothing
    has started, so arming again is what the user asked for. A START_TRAJECTORY whose ACK is
    lost is taken as accepted once the telemetry shows the trajectory running (repeating it
    then could only be refused, and arming again would restart the path). Any other refusal
    (e-stop, a fault, a bad field) is raised at once.
    """
    deadline = time.monotonic() + START_DEADLINE_S
    effect = _trajectory_running if command == "START_TRAJECTORY" else None
    while True:
        conn.command("ARM")
        try:
            conn.request(command, "ACK", fields=fields, effect=effect)
            return
        except CommandRefused as exc:
            if exc.code_name != "not_armed" or time.monotonic() > deadline:
                raise


def main(args: argparse.Namespace) -> int:
    err = sys.stderr
    fields = trajectory_fields(args)
    params: dict[str, int] = {}
    if args.params is not None:
        try:
            params = read_param_file(args.params)
        except ParamError as exc:
            raise CliError(str(exc)) from None
    conn = Connection(args.port, hello_timeout=args.hello_timeout, log=err)
    rec: Recorder | None = None
    summary: dict[str, Any] = {}
    outcome = "not started"
    try:
        conn.open()
        mode = DEFAULT.enums
        conn.command(
            "SET_MODE",
            controller=int(mode["ControllerMode"][args.controller.upper()]),
            inner=int(mode["InnerLoopMode"][args.inner.upper()]),
        )
        if params:
            apply_values(conn, params)
            print(f"fuzzydrive: {len(params)} parameters from {args.params}", file=err)
        check_limits(conn, args)
        meta = {
            "run": f"trajectory={args.trajectory} controller={args.controller} "
            f"inner={args.inner} speed_m_s={args.speed} radius_m={args.radius} "
            f"length_m={args.length} laps={args.laps} direction={args.direction} "
            f"offset_x_m={args.offset_x} offset_y_m={args.offset_y} "
            f"offset_heading_deg={args.offset_heading} duration_s={args.duration}",
            "params_file": str(args.params) if args.params else "none",
        }
        try:
            rec = Recorder(conn, args.output, meta=meta, progress=None if args.quiet else err)
            rec.start()
        except OSError as exc:
            raise cannot_write(args.output, exc) from None
        arm_and_start(conn, fields)
        print("fuzzydrive: armed", file=err)
        print(f"fuzzydrive: {args.trajectory} started ({args.controller}/{args.inner})", file=err)
        outcome = "running"
        watch = TrajectoryWatch(args.tail)

        def stop(r: Recorder) -> bool:
            nonlocal outcome
            if r.segment > 0:  # the port was lost (an Uno reboots when reopened), or it rebooted
                outcome = (
                    "interrupted (robot restarted)" if r.restarts else "interrupted (port lost)"
                )
                return True
            ended = watch(r)
            outcome = watch.outcome
            return ended

        limit = None if args.duration is None else args.duration + args.tail
        problem = record(
            conn, rec, limit, 5.0, stop, port_return_s=PORT_RETURN_S, keepalive_s=KEEPALIVE_S
        )
        if outcome == "running":
            outcome = "duration reached" if problem is None else "interrupted"
        if problem is not None:
            raise CliError(problem)
        if conn.port is not None:
            try:
                conn.command("STOP_TRAJECTORY")
            except LinkError as exc:
                print(f"fuzzydrive: STOP_TRAJECTORY: {exc}", file=err)
    except KeyboardInterrupt as exc:
        outcome = "interrupted (SIGTERM)" if isinstance(exc, Terminated) else "interrupted (Ctrl-C)"
        print("\nfuzzydrive: interrupted", file=err)
    except LogWriteError as exc:  # disk full, size limit: disarmed below, flushed rows stay
        outcome = "interrupted (log file)"
        raise cannot_write(args.output, exc) from None
    except (LinkError, PortError, ParamError, PortLost) as exc:
        raise CliError(str(exc)) from None
    finally:
        if conn.hello is not None:
            safe_disarm(conn, err)
        if rec is not None and rec.writer is not None:
            summary = rec.finish()
            print_summary(summary)
        conn.close()
    summary["outcome"] = outcome
    if rec is not None and rec.writer is not None and outcome != "not started":
        m = tracking_metrics(args.output)
        if isinstance(m, str):
            print(f"fuzzydrive: {m}", file=err)
        else:
            summary["tracking"] = m
            print(f"fuzzydrive: {tracking_line(m, summary.get('lost_frames', 0))}", file=err)
    print(f"fuzzydrive: run ended: {outcome}", file=err)
    if args.json:
        print_json(summary)
    return 0 if outcome in ("done", "duration reached") else 1
