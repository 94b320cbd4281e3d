"""Load and validate the protocol definition (messages.toml): canonical form and fingerprints."""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

#: CRC seed of the frozen messages (HELLO, HELLO_REQUEST), the same for every schema version.
FROZEN_CRC_SEED = 0xFFFF

#: Wire types: name -> (size in bytes, signed).
WIRE_TYPES: dict[str, tuple[int, bool]] = {
    "u8": (1, False),
    "i8": (1, True),
    "u16": (2, False),
    "i16": (2, True),
    "u32": (4, False),
    "i32": (4, True),
}

#: Storage types a parameter may have in the firmware (the wire value is always i32).
PARAM_TYPES = ("u8", "i16", "u16", "i32")

#: Layouts frozen for all protocol versions: name -> (id, [(field, wire type)]).
#: Changing these breaks the ability of any host to identify any firmware: do not.
FROZEN_LAYOUTS: dict[str, tuple[int, list[tuple[str, str]]]] = {
    "HELLO": (
        0x01,
        [
            ("fw_major", "u8"),
            ("fw_minor", "u8"),
            ("fw_patch", "u8"),
            ("protocol_version", "u16"),
            ("schema_hash", "u32"),
            ("gain_table_hash", "u32"),
            ("loop_rate_hz", "u16"),
            ("reset_cause", "u8"),
            ("flags", "u8"),
            ("build_flags", "u8"),
        ],
    ),
    "HELLO_REQUEST": (0x02, []),
}

#: Message-id ranges by kind (inclusive).
ID_RANGES: dict[str, tuple[int, int]] = {
    "meta": (0x01, 0x0F),
    "to_robot": (0x10, 0x3F),
    "to_host": (0x40, 0x7F),
    "sim": (0xE0, 0xFE),
}

DIRECTIONS = ("to_robot", "to_host")


class SchemaError(ValueError):
    """The protocol definition is invalid; the message names the offending entry."""


def _range_of(wire_type: str) -> tuple[int, int]:
    size, signed = WIRE_TYPES[wire_type]
    bits = 8 * size
    if signed:
        return -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    return 0, (1 << bits) - 1


@dataclass(frozen=True)
class EnumValue:
    """One member of an enumeration."""

    name: str
    value: int
    description: str


@dataclass(frozen=True)
class EnumDef:
    """An enumeration (or, with ``bits``, a set of flag bits) published as data."""

    name: str
    description: str
    values: tuple[EnumValue, ...]
    bits: bool = False

    def by_name(self) -> dict[str, int]:
        """Map member name -> value."""
        return {v.name: v.value for v in self.values}

    def by_value(self) -> dict[int, str]:
        """Map value -> member name."""
        return {v.value: v.name for v in self.values}


@dataclass(frozen=True)
class FieldDef:
    """A message field: fixed-width little-endian integer with a unit.

    ``type`` is the wire type (``u8`` ... ``i32``); ``enum`` names an enumeration whose values
    the field carries (wire type u8). ``lo``/``hi`` is the allowed range (type range unless the
    definition narrows it).
    """

    name: str
    type: str
    unit: str
    description: str
    enum: str | None
    lo: int
    hi: int
    narrowed: bool

    @property
    def size(self) -> int:
        """Size on the wire [bytes]."""
        return WIRE_TYPES[self.type][0]

    @property
    def signed(self) -> bool:
        """True for i8/i16/i32."""
        return WIRE_TYPES[self.type][1]


@dataclass(frozen=True)
class MessageDef:
    """A message: id, name, direction and ordered fields."""

    id: int
    name: str
    direction: str
    description: str
    fields: tuple[FieldDef, ...]
    frozen: bool = False
    sim_only: bool = False

    @property
    def size(self) -> int:
        """Payload size [bytes] (fixed: every message has exactly one length)."""
        return sum(f.size for f in self.fields)

    @property
    def camel(self) -> str:
        """CamelCase name, e.g. ``PARAM_SET`` -> ``ParamSet``."""
        return "".join(p.capitalize() for p in self.name.split("_"))


@dataclass(frozen=True)
class ParamDef:
    """A tunable parameter: the wire value is an i32 in a scaled integer unit.

    Physical value = ``value * scale`` in ``unit``.
    """

    id: int
    name: str
    type: str
    enum: str | None
    unit: str
    scale: float
    min: int
    max: int
    default: int
    description: str


@dataclass(frozen=True)
class Schema:
    """A validated protocol definition and its fingerprints."""

    protocol_version: int
    enums: dict[str, EnumDef]
    messages: tuple[MessageDef, ...]
    params: tuple[ParamDef, ...]
    canonical: bytes
    source_sha256: str
    hash32: int = field(init=False)
    fingerprint16: int = field(init=False)

    def __post_init__(self) -> None:
        digest = hashlib.sha256(self.canonical).digest()
        h32 = int.from_bytes(digest[:4], "little")
        object.__setattr__(self, "hash32", h32)
        object.__setattr__(self, "fingerprint16", fingerprint16_of(h32))

    def message(self, name_or_id: str | int) -> MessageDef:
        """Look a message up by name or id; KeyError if unknown."""
        for m in self.messages:
            if name_or_id in (m.name, m.id):
                return m
        raise KeyError(name_or_id)

    def param(self, name_or_id: str | int) -> ParamDef:
        """Look a parameter up by name or id; KeyError if unknown."""
        for p in self.params:
            if name_or_id in (p.name, p.id):
                return p
        raise KeyError(name_or_id)

    def crc_seed(self, msg_id: int) -> int:
        """CRC init value of frames carrying ``msg_id`` (frozen messages use FROZEN_CRC_SEED)."""
        if msg_id in FROZEN_IDS:
            return FROZEN_CRC_SEED
        return self.fingerprint16

    def firmware_messages(self) -> tuple[MessageDef, ...]:
        """Messages the firmware knows (not sim_only)."""
        return tuple(m for m in self.messages if not m.sim_only)

    def max_payload(self, include_sim: bool = False) -> int:
        """Largest payload [bytes] of the firmware messages (or of all, with ``include_sim``)."""
        msgs = self.messages if include_sim else self.firmware_messages()
        return max(m.size for m in msgs)


FROZEN_IDS = frozenset(v[0] for v in FROZEN_LAYOUTS.values())


def fingerprint16_of(hash32: int) -> int:
    """The 16-bit CRC seed derived from a 32-bit schema hash (as reported in HELLO).

    XOR of the two halves; a result equal to the frozen seed is moved off it so that a
    schema-seeded frame can never be mistaken for a frozen one.
    """
    fp = (hash32 & 0xFFFF) ^ (hash32 >> 16)
    if fp == FROZEN_CRC_SEED:
        fp ^= 0x0001
    return fp


def _need(d: dict[str, Any], key: str, typ: type | tuple[type, ...], where: str) -> Any:
    if key not in d:
        raise SchemaError(f"{where}: missing '{key}'")
    val = d[key]
    if not isinstance(val, typ) or (typ is int and isinstance(val, bool)):
        raise SchemaError(f"{where}: '{key}' has the wrong type ({type(val).__name__})")
    return val


#: Names that cannot be C++ identifiers or collide with Arduino macros.
_CXX_KEYWORDS = (
    "auto bool break case char class const default delete do double else enum explicit extern "
    "false float for friend goto if inline int long mutable namespace new operator private "
    "protected public register return short signed sizeof static struct switch template this "
    "throw true try typedef union unsigned using virtual void volatile while"
)
_ARDUINO_MACROS = "min max abs round constrain bit"
RESERVED_NAMES = frozenset(_CXX_KEYWORDS.split() + _ARDUINO_MACROS.split())


def _check_ident(name: str, where: str, upper: bool = False) -> None:
    if name in RESERVED_NAMES:
        raise SchemaError(f"{where}: {name!r} is reserved (C++ keyword or Arduino macro)")
    ok = name.replace("_", "").isalnum() and name[0].isalpha() and name.isascii()
    ok = ok and (name.isupper() if upper else name == name.lower())
    if not ok:
        raise SchemaError(f"{where}: bad name {name!r}")


def _parse_enums(raw: dict[str, Any]) -> dict[str, EnumDef]:
    enums: dict[str, EnumDef] = {}
    for ename, body in raw.items():
        where = f"enum {ename}"
        if not (ename.isidentifier() and ename[0].isupper()):
            raise SchemaError(f"{where}: enum names are CamelCase")
        vals: list[EnumValue] = []
        for i, v in enumerate(_need(body, "values", list, where)):
            w = f"{where} value #{i}"
            name = _need(v, "name", str, w)
            _check_ident(name, w)
            value = _need(v, "value", int, w)
            if not 0 <= value <= 255:
                raise SchemaError(f"{w}: value {value} does not fit u8")
            vals.append(EnumValue(name, value, str(v.get("description", ""))))
        if len({v.name for v in vals}) != len(vals) or len({v.value for v in vals}) != len(vals):
            raise SchemaError(f"{where}: duplicate member name or value")
        bits = bool(body.get("bits", False))
        if bits and any(v.value & (v.value - 1) or v.value == 0 for v in vals):
            raise SchemaError(f"{where}: bit values must be single bits")
        enums[ename] = EnumDef(ename, str(body.get("description", "")), tuple(vals), bits)
    return enums


def _parse_type(typ: str, enums: dict[str, EnumDef], where: str) -> tuple[str, str | None]:
    if typ.startswith("enum:"):
        ename = typ[5:]
        if ename not in enums:
            raise SchemaError(f"{where}: unknown enum {ename!r}")
        return "u8", ename
    return typ, None


def _parse_field(raw: dict[str, Any], enums: dict[str, EnumDef], where: str) -> FieldDef:
    name = _need(raw, "name", str, where)
    _check_ident(name, where)
    wire, enum = _parse_type(_need(raw, "type", str, where), enums, where)
    if wire not in WIRE_TYPES:
        raise SchemaError(f"{where}: unknown type {wire!r}")
    unit = _need(raw, "unit", str, where)
    tlo, thi = _range_of(wire)
    lo = int(raw.get("min", tlo))
    hi = int(raw.get("max", thi))
    if not tlo <= lo <= hi <= thi:
        raise SchemaError(f"{where}: range [{lo}, {hi}] outside {wire} [{tlo}, {thi}]")
    narrowed = (lo, hi) != (tlo, thi)
    return FieldDef(name, wire, unit, str(raw.get("description", "")), enum, lo, hi, narrowed)


def _parse_message(raw: dict[str, Any], enums: dict[str, EnumDef]) -> MessageDef:
    where = f"message {raw.get('name', '?')}"
    name = _need(raw, "name", str, where)
    _check_ident(name, where, upper=True)
    mid = _need(raw, "id", int, where)
    direction = _need(raw, "direction", str, where)
    if direction not in DIRECTIONS:
        raise SchemaError(f"{where}: direction must be one of {DIRECTIONS}")
    frozen = bool(raw.get("frozen", False))
    sim_only = bool(raw.get("sim_only", False))
    fields = tuple(
        _parse_field(f, enums, f"{where} field #{i}")
        for i, f in enumerate(_need(raw, "fields", list, where))
    )
    if len({f.name for f in fields}) != len(fields):
        raise SchemaError(f"{where}: duplicate field name")
    kind = "sim" if sim_only else ("meta" if mid <= 0x0F else direction)
    lo, hi = ID_RANGES[kind]
    if not lo <= mid <= hi:
        raise SchemaError(f"{where}: id 0x{mid:02X} outside the {kind} range 0x{lo:02X}-0x{hi:02X}")
    desc = str(raw.get("description", ""))
    msg = MessageDef(mid, name, direction, desc, fields, frozen, sim_only)
    if sum(f.size for f in fields) > 250:
        raise SchemaError(f"{where}: payload larger than 250 bytes")
    return msg


def _check_frozen(messages: tuple[MessageDef, ...]) -> None:
    by_name = {m.name: m for m in messages}
    for name, (mid, layout) in FROZEN_LAYOUTS.items():
        m = by_name.get(name)
        if m is None:
            raise SchemaError(f"frozen message {name} is missing")
        actual = [(f.name, f.type) for f in m.fields]
        if m.id != mid or actual != layout or not m.frozen:
            raise SchemaError(
                f"message {name}: its layout is frozen for all versions "
                f"(id 0x{mid:02X}, fields {layout}, frozen = true); it cannot change"
            )
    for m in messages:
        if m.frozen and m.name not in FROZEN_LAYOUTS:
            raise SchemaError(f"message {m.name}: only {sorted(FROZEN_LAYOUTS)} may be frozen")


def _parse_param(raw: dict[str, Any], enums: dict[str, EnumDef]) -> ParamDef:
    where = f"param {raw.get('name', '?')}"
    name = _need(raw, "name", str, where)
    _check_ident(name, where)
    pid = _need(raw, "id", int, where)
    if not 1 <= pid <= 254:
        raise SchemaError(f"{where}: id must be 1..254")
    typ, enum = _parse_type(_need(raw, "type", str, where), enums, where)
    if typ not in PARAM_TYPES:
        raise SchemaError(f"{where}: type must be one of {PARAM_TYPES} or enum:<Name>")
    scale = _need(raw, "scale", (int, float), where)
    lo = _need(raw, "min", int, where)
    hi = _need(raw, "max", int, where)
    default = _need(raw, "default", int, where)
    tlo, thi = _range_of(typ)
    if not tlo <= lo <= default <= hi <= thi:
        raise SchemaError(f"{where}: need {typ} min {tlo} <= min <= default <= max <= {thi}")
    if enum is not None:
        values = set(enums[enum].by_value())
        if not {lo, hi, default} <= values or set(range(lo, hi + 1)) - values:
            raise SchemaError(f"{where}: min/max/default must span values of {enum}")
    return ParamDef(
        pid,
        name,
        typ,
        enum,
        _need(raw, "unit", str, where),
        float(scale),
        lo,
        hi,
        default,
        str(raw.get("description", "")),
    )


def canonical_form(raw: dict[str, Any]) -> bytes:
    """Canonical bytes of a definition: everything but descriptions, sorted JSON.

    The schema hash (and so the CRC seed) is the sha256 of these bytes, so a change of any
    id, name, type, unit, range or default changes it, while editing prose does not.
    """

    def strip(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: strip(v) for k, v in sorted(obj.items()) if k != "description"}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj

    return json.dumps(strip(raw), sort_keys=True, separators=(",", ":")).encode()


def parse_schema(text: str) -> Schema:
    """Parse and validate a definition given as TOML text.

    Raises
    ------
    SchemaError
        With the offending entry named.
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SchemaError(f"not valid TOML: {exc}") from exc
    return build_schema(raw, hashlib.sha256(text.encode()).hexdigest())


def build_schema(raw: dict[str, Any], source_sha256: str = "") -> Schema:
    """Validate a definition already parsed from TOML (``source_sha256``: of its text).

    Raises
    ------
    SchemaError
        With the offending entry named.
    """
    version = _need(raw, "protocol_version", int, "definition")
    if not 0 <= version <= 0xFFFF:
        raise SchemaError("protocol_version must fit u16")
    enums = _parse_enums(raw.get("enums", {}))
    messages = tuple(
        sorted((_parse_message(m, enums) for m in raw.get("message", [])), key=lambda m: m.id)
    )
    for a, b in itertools.pairwise(messages):
        if a.id == b.id:
            raise SchemaError(f"messages {a.name} and {b.name} share id 0x{a.id:02X}")
    if len({m.name for m in messages}) != len(messages):
        raise SchemaError("duplicate message name")
    _check_frozen(messages)
    params = tuple(
        sorted((_parse_param(p, enums) for p in raw.get("param", [])), key=lambda p: p.id)
    )
    if len({p.id for p in params}) != len(params) or len({p.name for p in params}) != len(params):
        raise SchemaError("duplicate parameter id or name")
    return Schema(
        protocol_version=version,
        enums=enums,
        messages=messages,
        params=params,
        canonical=canonical_form(raw),
        source_sha256=source_sha256,
    )


def definition_text() -> str:
    """Text of the packaged definition (``fuzzydrive/protocol/messages.toml``)."""
    return resources.files("fuzzydrive.protocol").joinpath("messages.toml").read_text("utf-8")


def load_schema(path: str | Path | None = None) -> Schema:
    """Load and validate a definition file (default: the packaged messages.toml)."""
    text = definition_text() if path is None else Path(path).read_text("utf-8")
    return parse_schema(text)


#: Path of the definition relative to the repository root (for banners and messages).
DEFINITION_REPO_PATH = "host/fuzzydrive/protocol/messages.toml"
