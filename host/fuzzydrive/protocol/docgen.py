"""Generate the message, enumeration and parameter tables of docs/protocol.md."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from fuzzydrive.protocol.codec import FRAME_OVERHEAD
from fuzzydrive.protocol.cppgen import write_or_check
from fuzzydrive.protocol.schema import FROZEN_CRC_SEED, MessageDef, Schema, load_schema

DOC_REPO_PATH = "docs/protocol.md"
REGEN_COMMAND = "python -m fuzzydrive.protocol.docgen docs/protocol.md"
BEGIN = "<!-- BEGIN GENERATED TABLES (fuzzydrive.protocol.docgen) — do not edit by hand -->"
END = "<!-- END GENERATED TABLES -->"

#: Link speed and rate the telemetry budget is stated for: a Bluetooth serial module (HC-05/HC-06)
#: at its usual 38,400 baud, the 50 Hz loop; the load must stay at or below 60 %.
BAUD = 38400
TELEMETRY_HZ = 50
LOAD_MAX_PERCENT = 60.0


def wire_size(m: MessageDef) -> int:
    """Bytes on the wire of a frame of ``m``: payload + 4, one COBS code byte, the delimiter."""
    n = m.size + FRAME_OVERHEAD
    return n + 1 + n // 254 + 1


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _default(schema: Schema, param: str) -> int:
    return int(next(p.default for p in schema.params if p.name == param))


def telemetry_budget(schema: Schema) -> tuple[int, int, float, float]:
    """Wire sizes of TELEMETRY and TELEMETRY_DIAG [bytes], the diagnostic frame's rate at the
    default diag_divider [Hz], and both streams' share of BAUD (8N1) at 50 Hz [%]."""
    fast = wire_size(schema.message("TELEMETRY"))
    diag = wire_size(schema.message("TELEMETRY_DIAG"))
    div = _default(schema, "diag_divider")
    diag_hz = TELEMETRY_HZ / div if div else 0.0
    bytes_s = fast * TELEMETRY_HZ / _default(schema, "telemetry_divider") + diag * diag_hz
    return fast, diag, diag_hz, 100.0 * bytes_s * 10 / BAUD


def render_tables(schema: Schema) -> str:
    """Markdown of the generated section (between the BEGIN/END markers, markers included)."""
    out: list[str] = [BEGIN, ""]
    fast, diag, diag_hz, share = telemetry_budget(schema)
    out += [
        f"Protocol version {schema.protocol_version}; schema hash `0x{schema.hash32:08X}`; "
        f"CRC seed (fingerprint) `0x{schema.fingerprint16:04X}`; frozen seed "
        f"`0x{FROZEN_CRC_SEED:04X}`; largest firmware payload {schema.max_payload()} B.",
        "",
        f"Telemetry at the default rates: TELEMETRY {fast} B on the wire at {TELEMETRY_HZ} Hz, "
        f"TELEMETRY_DIAG {diag} B at {diag_hz:g} Hz: **{share:.1f} %** of {BAUD} baud "
        f"(8N1, {BAUD // 10} B/s; the budget is {LOAD_MAX_PERCENT:g} %).",
        "",
        "### Messages",
        "",
        "| id | name | direction | payload B | wire B | description |",
        "|---|---|---|---|---|---|",
    ]
    for m in schema.messages:
        tags = []
        if m.frozen:
            tags.append("frozen")
        if m.sim_only:
            tags.append("sim only")
        name = f"`{m.name}`" + (f" ({', '.join(tags)})" if tags else "")
        out.append(
            f"| 0x{m.id:02X} | {name} | {m.direction} | {m.size} | {wire_size(m)} "
            f"| {_cell(m.description)} |"
        )
    out.append("")
    for m in schema.messages:
        if not m.fields:
            continue
        out += [
            f"#### {m.name} (0x{m.id:02X})",
            "",
            "| offset | field | type | unit | range | description |",
            "|---|---|---|---|---|---|",
        ]
        off = 0
        for f in m.fields:
            typ = f"u8 enum {f.enum}" if f.enum else f.type
            rng = f"{f.lo}..{f.hi}" if f.narrowed else ""
            out.append(
                f"| {off} | `{f.name}` | {typ} | {_cell(f.unit)} | {rng} | {_cell(f.description)} |"
            )
            off += f.size
        out.append("")
    out += ["### Enumerations", ""]
    for e in schema.enums.values():
        kind = "bits" if e.bits else "values"
        out += [
            f"#### {e.name} ({kind})",
            "",
            _cell(e.description),
            "",
            "| value | name | description |",
            "|---|---|---|",
        ]
        for v in e.values:
            val = f"0x{v.value:02X}" if e.bits else str(v.value)
            out.append(f"| {val} | `{v.name}` | {_cell(v.description)} |")
        out.append("")
    out += [
        "### Parameters",
        "",
        "Wire value: int32 in the scaled unit; physical = value × scale.",
        "",
        "| id | name | type | unit | scale | min | max | default | description |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in schema.params:
        typ = f"enum {p.enum}" if p.enum else p.type
        out.append(
            f"| {p.id} | `{p.name}` | {typ} | {_cell(p.unit)} | {p.scale:g} | {p.min} | {p.max} "
            f"| {p.default} | {_cell(p.description)} |"
        )
    out += ["", END]
    return "\n".join(out)


def splice(doc: str, tables: str) -> str:
    """Replace the generated section of ``doc`` (ValueError if its markers are missing)."""
    start = doc.find(BEGIN)
    end = doc.find(END)
    if start < 0 or end < start:
        raise ValueError(f"markers {BEGIN!r} ... {END!r} not found")
    return doc[:start] + tables + doc[end + len(END) :]


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m fuzzydrive.protocol.docgen [PATH] [--check]``."""
    parser = argparse.ArgumentParser(
        prog="python -m fuzzydrive.protocol.docgen", description=__doc__
    )
    parser.add_argument("path", type=Path, nargs="?", default=Path(DOC_REPO_PATH))
    parser.add_argument("--check", action="store_true", help="exit 1 if the tables are stale")
    args = parser.parse_args(argv)
    path: Path = args.path
    if not path.is_file():
        print(
            f"fuzzydrive: error: {path} not found (the page whose tables to update)",
            file=sys.stderr,
        )
        return 2
    try:
        text = splice(path.read_text("utf-8"), render_tables(load_schema()))
    except ValueError as exc:
        print(f"{path}: {exc}", file=sys.stderr)
        return 1
    return write_or_check(path, text, args.check, f"python -m fuzzydrive.protocol.docgen {path}")


if __name__ == "__main__":
    sys.exit(main())
