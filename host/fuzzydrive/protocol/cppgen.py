"""Generate firmware/generated/protocol.h (C++14, no STL, no heap) from the protocol definition."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from fuzzydrive import __version__
from fuzzydrive.protocol.schema import (
    DEFINITION_REPO_PATH,
    FROZEN_CRC_SEED,
    FROZEN_IDS,
    EnumDef,
    FieldDef,
    MessageDef,
    Schema,
    load_schema,
)

HEADER_REPO_PATH = "firmware/generated/protocol.h"
REGEN_COMMAND = "python -m fuzzydrive.protocol.cppgen -o firmware/generated/protocol.h"

_CTYPE = {
    "u8": "uint8_t",
    "i8": "int8_t",
    "u16": "uint16_t",
    "i16": "int16_t",
    "u32": "uint32_t",
    "i32": "int32_t",
}
_PARAM_TYPE_CODE = {"u8": 0, "i16": 1, "u16": 2, "i32": 3}


def k_name(snake: str) -> str:
    """C++ constant name of a definition name: ``power_on`` -> ``kPowerOn``."""
    return "k" + "".join(p[:1].upper() + p[1:] for p in snake.split("_"))


def _comment(text: str) -> str:
    return text.replace("*/", "* /").replace("\n", " ")


def _enum(e: EnumDef) -> list[str]:
    lines = [f"/// {_comment(e.description)}"]
    if e.bits:
        lines.append(f"struct {e.name} {{")
        lines.append("  enum : uint8_t {")
        for v in e.values:
            lines.append(f"    {k_name(v.name)} = 0x{v.value:02X},  ///< {_comment(v.description)}")
        lines += ["  };", "};", ""]
    else:
        lines.append(f"enum class {e.name} : uint8_t {{")
        for v in e.values:
            lines.append(f"  {k_name(v.name)} = {v.value},  ///< {_comment(v.description)}")
        lines += ["};", ""]
    return lines


def _put(f: FieldDef, offset: int) -> str:
    return f"  detail::put_{f.type}(out + {offset}, m.{f.name});"


def _get(f: FieldDef, offset: int) -> str:
    return f"  out->{f.name} = detail::get_{f.type}(in + {offset});"


def _message(m: MessageDef) -> list[str]:
    lines = [
        f"/// {m.name} (0x{m.id:02X}, {m.direction}, {m.size} B): {_comment(m.description)}",
        f"struct {m.camel} {{",
        f"  enum : uint8_t {{ kId = 0x{m.id:02X}, kSize = {m.size} }};",
    ]
    for f in m.fields:
        parts = [f"{f.enum}:" if f.enum else (f"[{f.unit}]" if f.unit else "")]
        parts.append(f"range [{f.lo}, {f.hi}]." if f.narrowed else "")
        parts.append(_comment(f.description))
        doc = " ".join(p for p in parts if p)
        lines.append(f"  {_CTYPE[f.type]} {f.name};  ///< {doc}".rstrip())
    lines += ["};", ""]
    lines.append(f"inline uint8_t encode(const {m.camel}& m, uint8_t* out) {{")
    if not m.fields:
        lines += ["  (void)m;", "  (void)out;"]
    off = 0
    for f in m.fields:
        lines.append(_put(f, off))
        off += f.size
    lines += [f"  return {m.camel}::kSize;", "}", ""]
    lines.append(f"inline bool decode(const uint8_t* in, uint8_t len, {m.camel}* out) {{")
    if not m.fields:
        lines += ["  (void)in;", "  (void)out;", f"  return len == {m.camel}::kSize;", "}", ""]
        return lines
    lines.append(f"  if (len != {m.camel}::kSize) return false;")
    off = 0
    for f in m.fields:
        lines.append(_get(f, off))
        off += f.size
    lines += ["  return true;", "}", ""]
    return lines


_HELPERS = """\
namespace detail {
// Byte-wise little-endian (never memcpy a struct: AVR and x86 differ in padding).
inline void put_u8(uint8_t* p, uint8_t v) { p[0] = v; }
inline void put_i8(uint8_t* p, int8_t v) { p[0] = static_cast<uint8_t>(v); }
inline void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void put_i16(uint8_t* p, int16_t v) { put_u16(p, static_cast<uint16_t>(v)); }
inline void put_u32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>((v >> 8) & 0xFFu);
  p[2] = static_cast<uint8_t>((v >> 16) & 0xFFu);
  p[3] = static_cast<uint8_t>(v >> 24);
}
inline void put_i32(uint8_t* p, int32_t v) { put_u32(p, static_cast<uint32_t>(v)); }
inline uint8_t get_u8(const uint8_t* p) { return p[0]; }
inline int8_t get_i8(const uint8_t* p) { return static_cast<int8_t>(p[0]); }
inline uint16_t get_u16(const uint8_t* p) {
  return static_cast<uint16_t>(static_cast<uint16_t>(p[0]) |
                               static_cast<uint16_t>(static_cast<uint16_t>(p[1]) << 8));
}
inline int16_t get_i16(const uint8_t* p) { return static_cast<int16_t>(get_u16(p)); }
inline uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
inline int32_t get_i32(const uint8_t* p) { return static_cast<int32_t>(get_u32(p)); }
}  // namespace detail
"""


def _c_str_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def render_header(schema: Schema) -> str:
    """Text of protocol.h for ``schema``."""
    fw = schema.firmware_messages()
    sim = [m for m in schema.messages if m.sim_only]
    max_payload = schema.max_payload()
    max_frame = max_payload + 4
    out: list[str] = [
        f"// GENERATED by fuzzydrive {__version__} (fuzzydrive.protocol.cppgen) from",
        f"// {DEFINITION_REPO_PATH} (sha256 {schema.source_sha256}) — DO NOT EDIT.",
        f"// Regenerate: {REGEN_COMMAND}",
        "//",
        "// Serial protocol: message ids, payload structs with byte-wise little-endian",
        "// encode()/decode(), enumerations and the parameter table. C++14, no STL, no heap;",
        "// only <stdint.h>/<stddef.h>. Frame = COBS([msg_id][seq][payload][crc16 LE]) 0x00;",
        "// CRC-16/CCITT (poly 0x1021, non-reflected) seeded with crc_seed(msg_id). See",
        "// docs/protocol.md.",
        "#ifndef FD_GENERATED_PROTOCOL_H_",
        "#define FD_GENERATED_PROTOCOL_H_",
        "",
        "#include <stddef.h>",
        "#include <stdint.h>",
        "",
        "// The Uno HAL may define FD_PROGMEM as PROGMEM (then read fd::params::kTable with",
        "// pgm_read_*); portable code sees ordinary constant data.",
        "#ifndef FD_PROGMEM",
        "#define FD_PROGMEM",
        "#endif",
        "",
        "namespace fd {",
        "namespace proto {",
        "",
        f"constexpr uint16_t kProtocolVersion = {schema.protocol_version};",
        "/// First 4 bytes (little-endian) of sha256 of the canonical definition; sent in HELLO.",
        f"constexpr uint32_t kSchemaHash32 = 0x{schema.hash32:08X}UL;",
        "/// CRC seed of every non-frozen message: the two halves of kSchemaHash32 XORed.",
        f"constexpr uint16_t kSchemaFingerprint16 = 0x{schema.fingerprint16:04X}u;",
        "/// CRC seed of the frozen messages (HELLO, HELLO_REQUEST), the same in all versions.",
        f"constexpr uint16_t kFrozenCrcSeed = 0x{FROZEN_CRC_SEED:04X}u;",
        "/// Largest payload of a firmware message [bytes].",
        f"constexpr uint8_t kMaxPayload = {max_payload};",
        "/// msg_id + seq + crc16 around the payload [bytes].",
        "constexpr uint8_t kFrameOverhead = 4;",
        "/// Largest decoded frame [bytes].",
        f"constexpr uint8_t kMaxFrame = {max_frame};",
        "/// Largest frame on the wire: COBS code bytes and the 0x00 delimiter included [bytes].",
        f"constexpr uint8_t kMaxWireFrame = {max_frame + 1 + max_frame // 254 + 1};",
        'static_assert(kMaxFrame < 254, "one COBS block per frame is assumed by the link");',
        "",
        "// ---- enumerations ----",
        "",
    ]
    for e in schema.enums.values():
        out += _enum(e)
    out += ["/// Message ids (firmware set; simulator-only ids live in fd::proto::sim).",
            "enum class MsgId : uint8_t {"]  # fmt: skip
    for m in fw:
        out.append(f"  {k_name(m.name.lower())} = 0x{m.id:02X},")
    out += ["};", ""]
    out += [
        "/// X-macro over the firmware messages: X(StructName, id).",
        "#define FD_PROTO_MESSAGES(X) \\",
    ]
    out += [f"  X({m.camel}, 0x{m.id:02X}) \\" for m in fw]
    out += ["", ""]
    out.append("/// Payload size of message `msg_id` [bytes], or kUnknownSize.")
    out.append("constexpr uint8_t kUnknownSize = 0xFF;")
    out.append("constexpr uint8_t payload_size(uint8_t msg_id) {")
    out.append("  switch (msg_id) {")
    for m in fw:
        out.append(f"    case 0x{m.id:02X}: return {m.size};")
    out += ["    default: return kUnknownSize;", "  }", "}", ""]
    frozen = " || ".join(f"msg_id == 0x{i:02X}" for i in sorted(FROZEN_IDS))
    out += [
        "/// True for HELLO and HELLO_REQUEST: frozen layout, CRC seed kFrozenCrcSeed.",
        f"constexpr bool is_frozen(uint8_t msg_id) {{ return {frozen}; }}",
        "",
        "/// CRC seed of frames carrying `msg_id` for a given schema fingerprint.",
        "constexpr uint16_t crc_seed(uint8_t msg_id,",
        "                            uint16_t fingerprint = kSchemaFingerprint16) {",
        "  return is_frozen(msg_id) ? kFrozenCrcSeed : fingerprint;",
        "}",
        "",
        _HELPERS,
        "// ---- messages ----",
        "",
    ]
    for m in fw:
        out += _message(m)
    out += [
        "// ---- simulator-only messages: not part of the firmware build ----",
        "#ifdef FD_PROTO_WITH_SIM",
        "namespace sim {",
        "",
    ]
    for m in sim:
        out += _message(m)
    out += ["}  // namespace sim", "#endif  // FD_PROTO_WITH_SIM", "", "}  // namespace proto", ""]
    out += _params(schema)
    out += ["}  // namespace fd", "", "#endif  // FD_GENERATED_PROTOCOL_H_", ""]
    return "\n".join(out)


def _params(schema: Schema) -> list[str]:
    out = [
        "namespace params {",
        "",
        "/// Parameter ids (stable; the wire value is an int32 in the parameter's scaled unit).",
        "enum class ParamId : uint8_t {",
    ]
    for p in schema.params:
        out.append(f"  {k_name(p.name)} = {p.id},")
    out += [
        "};",
        "",
        "/// One row of the parameter table. `type` is a proto::ParamType value.",
        "struct ParamInfo {",
        "  uint8_t id;",
        "  uint8_t type;",
        "  int32_t min;",
        "  int32_t max;",
        "  int32_t def;",
        "};",
        "",
        f"constexpr uint8_t kCount = {len(schema.params)};",
        "",
        "/// Parameter table, sorted by id: {id, type, min, max, default}.",
        "static constexpr ParamInfo kTable[kCount] FD_PROGMEM = {",
    ]
    for p in schema.params:
        tcode = 4 if p.enum else _PARAM_TYPE_CODE[p.type]
        scale = f"x{p.scale:g}" if p.scale != 1 else ""
        unit = f"[{p.unit}{' ' + scale if scale else ''}]" if (p.unit or scale) else ""
        row = f"{{{p.id}, {tcode}, {p.min}L, {p.max}L, {p.default}L}},"
        out.append(f"    {row}  // {p.name} {unit}".rstrip())
    out += ["};", ""]
    out.append("/// Index of parameter `id` in kTable, or -1 (no table read: usable with PROGMEM).")
    out.append("constexpr int16_t index_of(uint8_t id) {")
    out.append("  switch (id) {")
    for i, p in enumerate(schema.params):
        out.append(f"    case {p.id}: return {i};")
    out += ["    default: return -1;", "  }", "}", ""]
    out.append("/// Defaults as constants (same values as kTable), for the core's initialisers.")
    for p in schema.params:
        out.append(f"constexpr int32_t {k_name('default_' + p.name)} = {p.default}L;")
    out += ["", "}  // namespace params", ""]
    return out


def write_or_check(path: Path, text: str, check: bool, command: str) -> int:
    """Write ``text`` to ``path``, or with ``check`` compare and report; return an exit code."""
    if check:
        current = path.read_text("utf-8") if path.exists() else None
        if current != text:
            state = "is missing" if current is None else "is out of date"
            print(f"{path} {state}; regenerate with: {command}", file=sys.stderr)
            return 1
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text("utf-8") != text:
        path.write_text(text, "utf-8")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m fuzzydrive.protocol.cppgen -o PATH [--check] [--definition F]``."""
    parser = argparse.ArgumentParser(
        prog="python -m fuzzydrive.protocol.cppgen", description=__doc__
    )
    parser.add_argument("-o", "--output", type=Path, default=Path(HEADER_REPO_PATH))
    parser.add_argument("--check", action="store_true", help="exit 1 if the file differs")
    parser.add_argument("--definition", type=Path, default=None, help="definition file")
    args = parser.parse_args(argv)
    schema = load_schema(args.definition)
    command = f"python -m fuzzydrive.protocol.cppgen -o {args.output}"
    if args.definition is not None:
        command += f" --definition {args.definition}"
    return write_or_check(args.output, render_header(schema), args.check, command)


if __name__ == "__main__":
    sys.exit(main())
