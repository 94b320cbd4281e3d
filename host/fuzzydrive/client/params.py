"""Parameters in physical units: conversion, range checks, and the parameter file (TOML).

Parameter file (docs/host-tools.md): TOML, one ``name = value`` per parameter, top level, in the
physical unit of the definition (messages.toml: physical = wire value x scale); enumerations by
name (``controller_mode = "hybrid"``). Parameters left out keep their current value. Written by
``fuzzydrive param dump`` and issue 7's tuner; read by ``fuzzydrive param apply``, ``fuzzydrive
run --params`` and the simulator.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from fuzzydrive.protocol import SCHEMA, Schema
from fuzzydrive.protocol.schema import ParamDef

FILE_HEADER = """\
# fuzzydrive parameter file: name = value in physical units (docs/host-tools.md).
# Load with `fuzzydrive param apply FILE --port P` or `fuzzydrive run --params FILE`.
"""


class ParamError(ValueError):
    """An unknown parameter or a value it cannot take (the message gives the reason)."""


def decimals(p: ParamDef) -> int:
    """Decimal places that show one wire step of ``p``."""
    return 0 if p.scale >= 1 else max(0, math.ceil(-math.log10(p.scale) - 1e-9))


def lookup(name: str, schema: Schema = SCHEMA) -> ParamDef:
    try:
        return schema.param(name)
    except KeyError:
        names = ", ".join(p.name for p in schema.params)
        raise ParamError(f"unknown parameter {name!r}; known: {names}") from None


def to_physical(p: ParamDef, wire: int, schema: Schema = SCHEMA) -> float | int | str:
    """Physical value of a wire value (enumerations: the member name)."""
    if p.enum is not None:
        return schema.enums[p.enum].by_value().get(int(wire), str(int(wire)))
    if p.scale == 1:
        return int(wire)
    return round(int(wire) * p.scale, decimals(p))


def fmt(p: ParamDef, wire: int, schema: Schema = SCHEMA) -> str:
    v = to_physical(p, wire, schema)
    return f"{v:.{decimals(p)}f}" if isinstance(v, float) else str(v)


def range_text(p: ParamDef, schema: Schema = SCHEMA) -> str:
    if p.enum is not None:
        return "|".join(v.name for v in schema.enums[p.enum].values)
    return f"{fmt(p, p.min, schema)}..{fmt(p, p.max, schema)}"


def to_wire(p: ParamDef, value: object, schema: Schema = SCHEMA) -> int:
    """Wire value of a physical value (a number, a numeric string, or an enumeration name).

    Raises
    ------
    ParamError
        Not a number, not a member, or outside [min, max] (the reason names the range in
        physical units; nothing is clamped).
    """
    unit = f" {p.unit}" if p.unit else ""
    if p.enum is not None:
        names = schema.enums[p.enum].by_name()
        if isinstance(value, str) and value in names:
            return names[value]
        try:
            wire = int(str(value))
        except ValueError:
            raise ParamError(f"{p.name}: {value!r} is not one of {range_text(p, schema)}") from None
    else:
        if isinstance(value, bool):
            raise ParamError(f"{p.name}: expected a number, got {value!r}")
        try:
            x = float(value) if isinstance(value, int | float | str) else math.nan
        except ValueError:
            raise ParamError(f"{p.name}: {value!r} is not a number") from None
        if not math.isfinite(x):
            raise ParamError(f"{p.name}: {value!r} is not a finite number")
        wire = round(x / p.scale)
    if not p.min <= wire <= p.max:
        raise ParamError(
            f"{p.name} = {value}{unit} is out of range: allowed {range_text(p, schema)}{unit} "
            "(nothing sent)"
        )
    return wire


def read_param_file(path: str | Path, schema: Schema = SCHEMA) -> dict[str, int]:
    """Wire values of a parameter file, every entry checked (name, type, range).

    Raises
    ------
    ParamError
        Unreadable TOML, unknown names, or bad values (all problems in one message).
    """
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParamError(f"{path}: {exc}") from None
    out: dict[str, int] = {}
    problems: list[str] = []
    for name, value in data.items():
        if isinstance(value, dict):
            problems.append(f"{name}: tables are not allowed (write name = value at top level)")
            continue
        try:
            out[name] = to_wire(lookup(name, schema), value, schema)
        except ParamError as exc:
            problems.append(str(exc).replace(" (nothing sent)", ""))
    if problems:
        raise ParamError(f"{path}: " + "; ".join(problems))
    return out


def param_file_text(values: Mapping[str, int], schema: Schema = SCHEMA, header: str = "") -> str:
    """TOML text of wire ``values`` (in definition order), one commented line each."""
    lines = [FILE_HEADER.rstrip("\n")]
    if header:
        lines += [f"# {h}" for h in header.splitlines()]
    for p in schema.params:
        if p.name not in values:
            continue
        v = to_physical(p, values[p.name], schema)
        text = (
            f'"{v}"'
            if isinstance(v, str)
            else (f"{v:.{decimals(p)}f}" if isinstance(v, float) else str(v))
        )
        unit = f"[{p.unit}] " if p.unit else ""
        lines.append(
            f"{p.name} = {text}  # {unit}{range_text(p, schema)}, "
            f"default {fmt(p, p.default, schema)}"
        )
    return "\n".join(lines) + "\n"


def write_param_file(
    path: str | Path, values: Mapping[str, int], schema: Schema = SCHEMA, header: str = ""
) -> None:
    """Write wire ``values`` as a parameter file (physical units)."""
    Path(path).write_text(param_file_text(values, schema, header), encoding="utf-8")
