"""`fuzzydrive param`: list, read and set parameters in physical units; EEPROM; files."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from fuzzydrive.client import CommandRefused, Connection, LinkError
from fuzzydrive.client.params import (
    ParamError,
    fmt,
    host_unit,
    lookup,
    range_text,
    read_param_file,
    to_physical,
    to_wire,
    write_param_file,
)
from fuzzydrive.cliutil import (
    add_json,
    add_port,
    cannot_write,
    connected,
    formatter,
    print_json,
)
from fuzzydrive.errors import CliError
from fuzzydrive.protocol import SCHEMA

EPILOG = """\
examples:
  fuzzydrive param list --port /dev/ttyACM0
  fuzzydrive param get kp_base ki_base --port /dev/ttyACM0
  fuzzydrive param set kp_base 2.5 controller_mode pid --port /dev/ttyACM0
  fuzzydrive param save --port /dev/ttyACM0        # RAM -> EEPROM (disarmed only)
  fuzzydrive param load --port /dev/ttyACM0        # EEPROM -> RAM
  fuzzydrive param reset --port /dev/ttyACM0       # compiled-in defaults (RAM)
  fuzzydrive param dump --port /dev/ttyACM0 -o robot.toml
  fuzzydrive param apply tuned.toml --port /dev/ttyACM0 [--save]

Values are in SI units (m, rad, s, V; ratios as plain numbers: the unit column), enumerations
by name. Values outside the range are refused before anything is sent; a value between two
steps of a parameter's resolution is stored as the nearest one, and said so on stderr.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "param",
        help="list, get and set parameters; save/load EEPROM; dump/apply parameter files",
        description="Robot parameters in physical units, with their ranges and defaults from "
        "the protocol definition (messages.toml).",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    ps = p.add_subparsers(dest="param_cmd", metavar="ACTION", required=True)

    def action(name: str, help_: str) -> argparse.ArgumentParser:
        a: argparse.ArgumentParser = ps.add_parser(
            name, help=help_, description=help_, epilog=EPILOG, formatter_class=formatter()
        )
        add_port(a)
        add_json(a)
        a.set_defaults(func=main)
        return a

    action("list", "every parameter: name, value, unit, range, default, description")
    g = action("get", "read parameters")
    g.add_argument("names", nargs="+", metavar="NAME")
    s = action(
        "set", "set parameters (RAM; `param save` to keep them): NAME VALUE [NAME VALUE ...]"
    )
    s.add_argument(
        "pairs",
        nargs="+",
        metavar="NAME VALUE",
        help="parameter names and physical values, alternating",
    )
    action("save", "write the parameters to EEPROM (refused while armed)")
    action("load", "reload the parameters from EEPROM")
    action("reset", "restore the compiled-in defaults (RAM; `param save` to keep them)")
    d = action("dump", "write every current value to a parameter file (TOML, physical units)")
    d.add_argument("-o", "--output", type=Path, required=True, metavar="FILE.toml")
    ap = action("apply", "set every parameter of a file (all checked before any is sent)")
    ap.add_argument("file", type=Path, metavar="FILE.toml")
    ap.add_argument("--save", action="store_true", help="then write them to EEPROM")


def read_all(conn: Connection) -> dict[str, int]:
    """Current wire values of every parameter in the definition."""
    return {p.name: int(conn.param_get(p.id)["value"]) for p in SCHEMA.params}


def apply_values(conn: Connection, values: dict[str, int]) -> dict[str, int]:
    """PARAM_SET each wire value (already range-checked); return what the robot reports."""
    out: dict[str, int] = {}
    for name, wire in values.items():
        p = lookup(name)
        try:
            out[name] = int(conn.param_set(p.id, wire)["value"])
        except CommandRefused as exc:
            raise CliError(
                f"{name} = {fmt(p, wire)}: {exc} (the robot's range differs from this host's "
                "definition?)"
                if exc.code_name == "out_of_range"
                else f"{name}: {exc}"
            ) from None
    return out


def _row(name: str, wire: int, minv: int, maxv: int, default: int) -> dict[str, Any]:
    p = lookup(name)
    return {
        "name": name,
        "id": p.id,
        "value": to_physical(p, wire),
        "wire": wire,
        "unit": host_unit(p),
        "min": to_physical(p, minv),
        "max": to_physical(p, maxv),
        "default": to_physical(p, default),
        "description": p.description,
    }


def main(args: argparse.Namespace) -> int:
    cmd = args.param_cmd
    # everything checkable is checked before the port is opened
    to_set: dict[str, int] = {}
    notes: list[str] = []
    try:
        if cmd == "set":
            if len(args.pairs) % 2:
                raise CliError("param set needs NAME VALUE pairs")
            for name, value in zip(args.pairs[::2], args.pairs[1::2], strict=True):
                to_set[name] = to_wire(lookup(name), value, notes=notes)
        elif cmd == "apply":
            to_set = read_param_file(args.file)
        elif cmd == "get":
            for n in args.names:
                lookup(n)
    except ParamError as exc:
        raise CliError(str(exc)) from None
    for note in notes:
        print(f"fuzzydrive: {note}", file=sys.stderr)

    result: Any = None
    with connected(args) as conn:
        try:
            if cmd in ("list", "get"):
                names = [p.name for p in SCHEMA.params] if cmd == "list" else args.names
                rows = []
                raw = []
                for n in names:
                    v = conn.param_get(lookup(n).id)
                    raw.append(v)
                    rows.append(
                        _row(
                            n,
                            int(v["value"]),
                            int(v["min_value"]),
                            int(v["max_value"]),
                            int(v["default_value"]),
                        )
                    )
                result = rows
                if cmd == "list":
                    w = max(len(r["name"]) for r in rows)
                    print(
                        f"{'name':<{w}}  {'value':>10}  {'unit':<10} {'range':<24} "
                        f"{'default':>10}  description"
                    )
                    for r, v in zip(rows, raw, strict=True):
                        p = lookup(r["name"])
                        rng = (
                            range_text(p)
                            if p.enum is not None
                            else f"{fmt(p, v['min_value'])}..{fmt(p, v['max_value'])}"
                        )
                        print(
                            f"{r['name']:<{w}}  {fmt(p, r['wire']):>10}  {host_unit(p):<10} "
                            f"{rng:<24} {fmt(p, v['default_value']):>10}  {p.description}"
                        )
                        if (v["min_value"], v["max_value"], v["default_value"]) != (
                            p.min,
                            p.max,
                            p.default,
                        ):
                            print(
                                f"  (the robot's range/default differ from the host's "
                                f"definition: {range_text(p)}, default {fmt(p, p.default)})"
                            )
                else:
                    for r in rows:
                        p = lookup(r["name"])
                        print(f"{r['name']} = {fmt(p, r['wire'])} {host_unit(p)}".rstrip())
            elif cmd in ("set", "apply"):
                got = apply_values(conn, to_set)
                for n, w in got.items():
                    p = lookup(n)
                    print(f"{n} = {fmt(p, w)} {host_unit(p)}".rstrip())
                if cmd == "apply" and args.save:
                    conn.command("PARAM_SAVE", timeout=2.0)
                    print("saved to EEPROM")
                result = {n: to_physical(lookup(n), w) for n, w in got.items()}
            elif cmd in ("save", "load", "reset"):
                conn.command(f"PARAM_{cmd.upper()}", timeout=2.0)
                print(
                    {
                        "save": "saved to EEPROM",
                        "load": "loaded from EEPROM",
                        "reset": "defaults restored (RAM)",
                    }[cmd]
                )
                result = {"ok": True}
            elif cmd == "dump":
                values = read_all(conn)
                assert conn.hello is not None
                h = conn.hello
                try:
                    write_param_file(
                        args.output,
                        values,
                        header=f"dumped from {conn.url}: firmware {h['fw_major']}."
                        f"{h['fw_minor']}.{h['fw_patch']}, schema 0x{int(h['schema_hash']):08X}",
                    )
                except OSError as exc:
                    raise cannot_write(args.output, exc) from None
                print(f"{len(values)} parameters written to {args.output}")
                result = {n: to_physical(lookup(n), w) for n, w in values.items()}
        except CommandRefused as exc:
            raise CliError(str(exc)) from None
        except LinkError as exc:
            raise CliError(str(exc)) from None
    if args.json:
        print_json(result)
    return 0
