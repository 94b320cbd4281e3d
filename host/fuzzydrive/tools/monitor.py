"""`fuzzydrive monitor`: a live view of the robot's telemetry in the terminal (plain ANSI)."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import Any, TextIO

from fuzzydrive.argtypes import positive
from fuzzydrive.client import Connection, LinkError, PortLost
from fuzzydrive.cliutil import (
    add_json,
    add_port,
    bits_names,
    connected,
    enum_name,
    formatter,
    print_json,
)
from fuzzydrive.errors import CliError
from fuzzydrive.protocol import Message

EPILOG = """\
examples:
  fuzzydrive monitor --port /dev/ttyACM0            # Ctrl-C to quit
  fuzzydrive monitor --port 'sim://?seed=1' --once  # one view, for scripts
  fuzzydrive monitor --port /tmp/fdsim --duration 10 | tee monitor.txt

On a terminal the view is redrawn in place; otherwise one summary line per update is printed.
No telemetry for 5 s (telemetry_divider = 0?) ends it with an error.
"""

#: No TELEMETRY for this long [s] while connected ends the monitor with an error.
STALL_S = 5.0


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "monitor",
        help="live view: pose, reference, errors, gains, tick time, counters, state",
        description="Show the latest telemetry, updated at --rate; the port is reopened if it "
        "vanishes.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument(
        "--rate",
        type=positive,
        default=None,
        metavar="HZ",
        help="updates per second (default 5 on a terminal, 1 otherwise)",
    )
    p.add_argument("--once", action="store_true", help="show one view and exit")
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        metavar="S",
        help="exit after S wall seconds (default: until Ctrl-C)",
    )
    add_json(p, "the last telemetry frame and the counters")
    p.set_defaults(func=main)


def view_lines(t: Message, conn: Connection, gt: Message | None = None) -> list[str]:
    """The monitor's text for one TELEMETRY frame (with the latest TELEMETRY_DIAG's fields)."""

    def m(v: int) -> str:
        return f"{v / 1000:8.3f}"

    s = conn.summary()
    flags = ",".join(bits_names("TelemetryFlags", t["flags"])) or "-"
    lines = [
        f"fuzzydrive monitor  {conn.url}   t = {t['t_ms'] / 1000:9.2f} s",
        f"state {enum_name('SafetyState', t['state']):<9} controller "
        f"{enum_name('ControllerMode', t['controller'])}/{enum_name('InnerLoopMode', t['inner'])}"
        f"  trajectory {enum_name('TrajectoryKind', t['traj_kind'])} "
        f"{enum_name('TrajectoryState', t['traj_state'])}  flags {flags}",
        f"pose       x {m(t['x_mm'])} m  y {m(t['y_mm'])} m  theta {m(t['theta_mrad'])} rad",
        f"reference  x {m(t['ref_x_mm'])} m  y {m(t['ref_y_mm'])} m  theta "
        f"{m(t['ref_theta_mrad'])} rad",
        f"error      along {m(t['e_x_mm'])} m  cross {m(t['e_y_mm'])} m  heading "
        f"{m(t['e_theta_mrad'])} rad  E {m(t['e_comp_mm'])} m",
        f"wheels     meas L {m(t['v_meas_l_mm_s'])} R {m(t['v_meas_r_mm_s'])} m/s   cmd L "
        f"{m(t['v_cmd_l_mm_s'])} R {m(t['v_cmd_r_mm_s'])} m/s   pwm {t['pwm_l']:4d} "
        f"{t['pwm_r']:4d} /255",
        f"gains      Kp {m(t['kp_milli'])}  Ki {m(t['ki_milli'])}  Kd {m(t['kd_milli'])}   "
        f"scale dKp {m(t['dkp_milli'])}  dKi {m(t['dki_milli'])}  dKd {m(t['dkd_milli'])}",
        f"tick       {t['exec_us']:6d} us  worst {t['exec_max_us']:6d} us",
        f"robot      crc errors {t['crc_errors']}  tick overruns {t['overruns']}  dropped tx "
        f"{t['dropped_tx']}",
        f"host       lost frames {s['lost_frames']}  crc errors {s['crc_errors']}  framing "
        f"{s['framing_errors']}  reconnects {s['reconnects']}",
    ]
    if gt is not None:
        lines.append(
            f"truth      x {gt['x_um'] / 1e6:8.3f} m  y {gt['y_um'] / 1e6:8.3f} m  theta "
            f"{gt['theta_urad'] / 1e6:8.3f} rad  (simulator)"
        )
    return lines


def one_line(t: Message, conn: Connection) -> str:
    s = conn.summary()
    return (
        f"t={t['t_ms'] / 1000:.2f}s state={enum_name('SafetyState', t['state'])} "
        f"ctl={enum_name('ControllerMode', t['controller'])} x={t['x_mm'] / 1000:.3f} "
        f"y={t['y_mm'] / 1000:.3f} th={t['theta_mrad'] / 1000:.3f} e_y={t['e_y_mm'] / 1000:.3f} "
        f"Kp={t['kp_milli'] / 1000:.3f} Ki={t['ki_milli'] / 1000:.3f} "
        f"Kd={t['kd_milli'] / 1000:.3f} exec={t['exec_us']}us lost={s['lost_frames']} "
        f"crc={s['crc_errors']}"
    )


def main(args: argparse.Namespace, out: TextIO | None = None) -> int:
    out = out if out is not None else sys.stdout
    tty = out.isatty()
    rate = args.rate if args.rate is not None else (5.0 if tty else 1.0)
    period = 1.0 / max(0.1, rate)
    last: Message | None = None  # the latest TELEMETRY with the latest TELEMETRY_DIAG's fields
    diag: Message | None = None
    gt: Message | None = None
    with connected(args) as conn:
        end = None if args.duration is None else time.monotonic() + args.duration
        next_draw = last_seen = time.monotonic()
        try:
            while end is None or time.monotonic() < end:
                try:
                    for msg in conn.poll(0.02):
                        if msg.name == "TELEMETRY_DIAG":
                            diag = msg
                        elif msg.name == "TELEMETRY" and diag is not None:
                            fields = {**diag.fields, **msg.fields}
                            last, last_seen = replace(msg, fields=fields), time.monotonic()
                        elif msg.name == "SIM_GROUND_TRUTH":
                            gt = msg
                except PortLost as exc:
                    print(f"fuzzydrive: {exc}; waiting for it to come back", file=sys.stderr)
                    conn.reopen(give_up_at=end)
                    last_seen = time.monotonic()
                    continue
                now = time.monotonic()
                if now - last_seen > STALL_S:
                    raise CliError(f"no telemetry for {STALL_S:.0f} s (telemetry_divider = 0?)")
                if last is None or now < next_draw:
                    continue
                next_draw = now + period
                if tty:
                    out.write("\x1b[H\x1b[J" + "\n".join(view_lines(last, conn, gt)) + "\n")
                else:
                    out.write(one_line(last, conn) + "\n")
                out.flush()
                if args.once:
                    break
        except KeyboardInterrupt:
            pass
        except LinkError as exc:
            raise CliError(str(exc)) from None
        if last is None:
            raise CliError("no telemetry received (telemetry_divider = 0?)")
        if args.json:
            print_json(
                {
                    "telemetry": {k: int(v) for k, v in last.fields.items()},
                    "host_counters": conn.summary(),
                }
            )
    return 0
