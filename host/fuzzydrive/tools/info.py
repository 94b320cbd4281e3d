"""`fuzzydrive info`: the robot's HELLO and STATUS in words, checked against this host."""

from __future__ import annotations

import argparse
from typing import Any

from fuzzydrive.client import Connection, LinkError, PortError, SchemaMismatch
from fuzzydrive.cliutil import (
    add_json,
    add_port,
    bits_names,
    enum_name,
    formatter,
    print_json,
)
from fuzzydrive.compiler import compile_table
from fuzzydrive.errors import CliError
from fuzzydrive.fuzzy import read_fis
from fuzzydrive.protocol import SCHEMA, Message
from fuzzydrive.resources import rules_file

EPILOG = """\
examples:
  fuzzydrive info --port /dev/ttyACM0
  fuzzydrive info --port 'sim://?seed=1' --json

A firmware built from another protocol definition is refused (exit 2) with a message saying
whether to update the firmware or the host tools.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "info",
        help="identify the robot: versions, hashes, reset cause, counters",
        description="Read HELLO and STATUS and show them in words, with the host's own schema "
        "and gain-table hashes beside the firmware's.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    add_json(p, "HELLO, STATUS and the checks")
    p.set_defaults(func=main)


#: The firmware's gain table: the packaged rule base compiled as the Makefile's `generated`
#: target does (firmware/generated/gain_table.h, kept current by `make check-generated`).
GAIN_RULES, GAIN_GRID, GAIN_FORMAT = "paper_gains.fis", 17, "int8"


def host_gain_table_hash() -> tuple[int | None, str]:
    """kTableHash32 of the gain table this host would compile into the firmware, and its source."""
    table = compile_table(read_fis(rules_file(GAIN_RULES)), GAIN_GRID, GAIN_FORMAT)
    return table.table_hash32, f"{GAIN_RULES} --grid {GAIN_GRID} --format {GAIN_FORMAT}"


def describe(hello: Message, status: Message | None) -> dict[str, Any]:
    gt_hash, gt_src = host_gain_table_hash()
    fw_gt = int(hello["gain_table_hash"])
    out: dict[str, Any] = {
        "firmware_version": f"{hello['fw_major']}.{hello['fw_minor']}.{hello['fw_patch']}",
        "protocol_version": int(hello["protocol_version"]),
        "schema_hash": f"0x{int(hello['schema_hash']):08X}",
        "host_protocol_version": SCHEMA.protocol_version,
        "host_schema_hash": f"0x{SCHEMA.hash32:08X}",
        "schema_match": int(hello["schema_hash"]) == SCHEMA.hash32,
        "gain_table_hash": f"0x{fw_gt:08X}",
        "host_gain_table_hash": None if gt_hash is None else f"0x{gt_hash:08X}",
        "host_gain_table_source": gt_src,
        "gain_table_match": None if gt_hash is None else gt_hash == fw_gt,
        "loop_rate_hz": int(hello["loop_rate_hz"]),
        "reset_cause": enum_name("ResetCause", hello["reset_cause"]),
        "flags": bits_names("HelloFlags", hello["flags"]),
        "build_flags": bits_names("BuildFlags", hello["build_flags"]),
    }
    if status is not None:
        st: dict[str, Any] = {k: int(v) for k, v in status.fields.items()}
        st["state"] = enum_name("SafetyState", st["state"])
        st["param_source"] = enum_name("ParamSource", st["param_source"])
        st["reset_cause"] = enum_name("ResetCause", st["reset_cause"])
        st["last_nack"] = "none" if st["last_nack"] == 0 else enum_name("NackCode", st["last_nack"])
        out["status"] = st
    return out


def render(d: dict[str, Any]) -> str:
    gt = d["gain_table_match"]
    gt_note = (
        "matches the host's"
        if gt
        else f"host has {d['host_gain_table_hash']}: rebuild and flash"
        if gt is False
        else "(no host table to compare)"
    )
    lines = [
        f"firmware        {d['firmware_version']}   "
        f"({'simulator' if 'simulator' in d['flags'] else 'robot'})",
        f"protocol        v{d['protocol_version']}, schema {d['schema_hash']} "
        f"(host v{d['host_protocol_version']} {d['host_schema_hash']}: "
        f"{'match' if d['schema_match'] else 'MISMATCH'})",
        f"gain table      {d['gain_table_hash']} {gt_note}",
        f"loop rate       {d['loop_rate_hz']} Hz",
        f"reset cause     {d['reset_cause']}",
        f"flags           {', '.join(d['flags']) or 'none'}; build: "
        f"{', '.join(d['build_flags']) or 'none'}",
    ]
    st = d.get("status")
    if st:
        lines += [
            f"state           {st['state']}",
            f"parameters      from {st['param_source']}",
            f"uptime          {st['uptime_ms'] / 1000:.1f} s",
            f"link (robot)    rx {st['rx_frames']} frames, crc errors {st['crc_errors']}, "
            f"framing errors {st['framing_errors']}, rx overruns {st['rx_overruns']}, "
            f"dropped tx {st['dropped_tx']}",
            f"tx ring         {st['tx_free']} of {st['tx_capacity']} B free",
            f"control loop    worst tick {st['exec_max_us']} us, overruns {st['tick_overruns']}",
            f"last NACK       {st['last_nack']}",
        ]
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    conn = Connection(args.port, hello_timeout=args.hello_timeout)
    try:
        try:
            conn.open()
        except SchemaMismatch as exc:
            raise CliError(str(exc)) from None
        assert conn.hello is not None
        status = conn.status()
        d = describe(conn.hello, status)
        d["port"] = conn.url
        d["host_counters"] = conn.summary()
    except (LinkError, PortError) as exc:
        raise CliError(str(exc)) from None
    finally:
        conn.close()
    print(f"port            {d['port']}")
    print(render(d))
    if args.json:
        print_json(d)
    return 0
