"""The protocol definition: validation, canonical form, fingerprints, frozen HELLO."""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Callable
from typing import Any

import pytest

from fuzzydrive.protocol import SchemaError, load_schema, parse_schema
from fuzzydrive.protocol.schema import (
    FROZEN_CRC_SEED,
    build_schema,
    definition_text,
    fingerprint16_of,
)


def _edit(old: str, new: str, count: int = 1) -> str:
    text = definition_text()
    assert old in text, old
    return text.replace(old, new, count)


def test_packaged_definition_loads() -> None:
    s = load_schema()
    names = {m.name for m in s.messages}
    required = {
        "HELLO", "HELLO_REQUEST", "STATUS_REQUEST", "ARM", "DISARM", "ESTOP", "CLEAR_FAULT",
        "SET_MODE", "START_TRAJECTORY", "STOP_TRAJECTORY", "TWIST", "PARAM_GET", "PARAM_SET",
        "PARAM_SAVE", "PARAM_LOAD", "PARAM_RESET", "ACK", "NACK", "PARAM_VALUE", "STATUS",
        "TELEMETRY",
    }  # fmt: skip
    assert required <= names
    assert s.fingerprint16 == fingerprint16_of(s.hash32)
    assert s.fingerprint16 != FROZEN_CRC_SEED
    assert all(m.sim_only == (m.id >= 0xE0) for m in s.messages)
    assert s.param("kp_base").default == 2000


def test_descriptions_do_not_change_the_hash() -> None:
    base = load_schema()
    other = parse_schema(_edit('description = "Command accepted."', 'description = "Okay."'))
    assert other.hash32 == base.hash32
    assert other.source_sha256 != base.source_sha256


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ('{ name = "v_mm_s", type = "i16"', '{ name = "v_mm_s", type = "i32"'),
        ("protocol_version = 3", "protocol_version = 4"),
        ('{ name = "busy", value = 8', '{ name = "busy", value = 10'),
    ],
)  # fmt: skip
def test_semantic_changes_change_the_hash(old: str, new: str) -> None:
    assert parse_schema(_edit(old, new)).hash32 != load_schema().hash32


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('{ name = "fw_patch", type = "u8"', '{ name = "fw_patch", type = "u16"', "frozen"),
        ("id = 0x01\n", "id = 0x03\n", "frozen"),
        ('name = "HELLO_REQUEST"\ndirection = "to_robot"\nfrozen = true',
         'name = "HELLO_REQUEST"\ndirection = "to_robot"', "frozen"),
        ("id = 0x18\n", "id = 0x48\n", "range"),
        ("id = 0x44\n", "id = 0x43\n", "share id"),
        ('{ name = "laps", type = "u8"', '{ name = "laps", type = "u9"', "unknown type"),
        ('type = "enum:NackCode"', 'type = "enum:Nope"', "unknown enum"),
        ('{ name = "direction", type = "i8", unit = "", min = -1, max = 1',
         '{ name = "direction", type = "i8", unit = "", min = -1, max = 200', "range"),
        ('{ name = "laps", type', '{ name = "default", type', "reserved"),
        ("protocol_version = 3", "protocol_version = [", "TOML"),
    ],
)  # fmt: skip
def test_invalid_definitions_are_refused(old: str, new: str, match: str) -> None:
    with pytest.raises(SchemaError, match=match):
        parse_schema(_edit(old, new))


def _raw() -> dict[str, Any]:
    return copy.deepcopy(tomllib.loads(definition_text()))


def _param(raw: dict[str, Any], name: str) -> dict[str, Any]:
    (p,) = (p for p in raw["param"] if p["name"] == name)
    return p


def test_param_changes_change_the_hash() -> None:
    base = build_schema(_raw())
    raw = _raw()
    _param(raw, "kp_base")["default"] += 1
    assert build_schema(raw).hash32 != base.hash32
    raw = _raw()
    _param(raw, "kp_base")["description"] = "edited"
    assert build_schema(raw).hash32 == base.hash32


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda p: p.update(default=p["max"] + 1), "default"),
        (lambda p: p.update(min=p["max"] + 1), "min"),
        (lambda p: p.update(max=1 << 40), "max"),
        (lambda p: p.update(name="wheelbase"), "duplicate"),
        (lambda p: p.update(id=0), "1..254"),
        (lambda p: p.update(type="f32"), "type"),
        (lambda p: p.pop("unit"), "unit"),
        (lambda p: p.update(scale="x"), "scale"),
    ],
)
def test_invalid_params_are_refused(edit: Callable[[dict[str, Any]], object], match: str) -> None:
    raw = _raw()
    edit(_param(raw, "kp_base"))
    with pytest.raises(SchemaError, match=match):
        build_schema(raw)


def test_enum_params_must_span_enum_values() -> None:
    raw = _raw()
    _param(raw, "controller_mode")["max"] = 9
    with pytest.raises(SchemaError, match="span"):
        build_schema(raw)


def test_enum_and_param_names_are_c_identifiers() -> None:
    s = load_schema()
    ident = re.compile(r"^[a-z][a-z0-9_]*$")
    for e in s.enums.values():
        assert all(ident.match(v.name) for v in e.values)
    assert all(ident.match(p.name) for p in s.params)
