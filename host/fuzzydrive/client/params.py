"""Parameters in SI units: conversion, range checks, and the parameter file (TOML).

The definition (messages.toml) gives each parameter the unit of its fixed-point wire value
(physical = wire x scale, e.g. ``omega_max`` in mrad/s, ``wheel_diameter`` in um). The host shows
and takes every value in SI units instead (m, rad, s, V; ratios as plain numbers): `host_unit`
and `host_scale` convert, so the wire's fixed-point units stay hidden from users.

Parameter file (docs/host-tools.md): TOML, one ``name = value`` per parameter, top level, in
those host units; enumerations by name (``controller_mode = "hybrid"``). Parameters left out
keep their current value. Written by ``fuzzydrive param dump`` and the tuner; read by
``fuzzydrive param apply``, ``fuzzydrive run --params`` and the simulator.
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


#: The definition's units that are not SI, with the SI unit the host uses and the factor from
#: one to the other. "ppm" parameters already have a scale of 1e-6: their physical value is
#: the ratio itself. Units not listed here are SI or counts already (rad/s, 1/s, duty/255,
#: count/rev, ticks); tests/tools/test_param.py checks every parameter's unit is one or other.
SI_UNITS: dict[str, tuple[str, float]] = {
    "mm": ("m", 1e-3),
    "mm/s": ("m/s", 1e-3),
    "mm/s^2": ("m/s^2", 1e-3),
    "mm/rad": ("m/rad", 1e-3),
    "um": ("m", 1e-6),
    "mrad": ("rad", 1e-3),
    "mrad/s": ("rad/s", 1e-3),
    "mrad/s^2": ("rad/s^2", 1e-3),
    "ms": ("s", 1e-3),
    "mV": ("V", 1e-3),
    "duty/(mm/s)": ("duty/(m/s)", 1e3),
    "duty/mm": ("duty/m", 1e3),
    "ppm": ("", 1.0),
}
#: Units of the definition that the host keeps as they are.
KEPT_UNITS = frozenset(
    {"", "rad", "rad/s", "rad/s^2", "1/s", "s", "m", "m/s", "V", "duty/255", "count/rev", "ticks"}
)


def host_unit(p: ParamDef) -> str:
    """The unit the host shows and takes for ``p`` (SI)."""
    return SI_UNITS.get(p.unit, (p.unit, 1.0))[0]


def host_scale(p: ParamDef) -> float:
    """Host value of one wire step of ``p`` (host value = wire x host_scale)."""
    return p.scale * SI_UNITS.get(p.unit, (p.unit, 1.0))[1]


def decimals(p: ParamDef) -> int:
    """Decimal places that show one wire step of ``p``."""
    step = host_scale(p)
    return 0 if step >= 1 else max(0, math.ceil(-math.log10(step) - 1e-9))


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
    step = host_scale(p)
    if step == 1:
        return int(wire)
    return round(int(wire) * step, decimals(p))


def fmt(p: ParamDef, wire: int, schema: Schema = SCHEMA) -> str:
    v = to_physical(p, wire, schema)
    return f"{v:.{decimals(p)}f}" if isinstance(v, float) else str(v)


def range_text(p: ParamDef, schema: Schema = SCHEMA) -> str:
    if p.enum is not None:
        return "|".join(v.name for v in schema.enums[p.enum].values)
    return f"{fmt(p, p.min, schema)}..{fmt(p, p.max, schema)}"


def to_wire(
    p: ParamDef, value: object, schema: Schema = SCHEMA, notes: list[str] | None = None
) -> int:
    """Wire value of a host value (a number, a numeric string, or an enumeration name).

    A number between two wire steps is stored as the nearest one; ``notes`` (when given)
    receives a line saying so ("stored ... : nearest representable").

    Raises
    ------
    ParamError
        Not a number, not a member, or outside [min, max] (the reason names the range in
        host units; nothing is clamped).
    """
    unit = f" {host_unit(p)}" if host_unit(p) else ""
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
        wire = round(x / host_scale(p))
        stored = wire * host_scale(p)
        if notes is not None and abs(stored - x) > 1e-9 * max(1.0, abs(x)):
            notes.append(
                f"{p.name}: stored {fmt(p, wire, schema)}{unit} for {value}{unit}: the nearest "
                f"representable value (resolution {fmt(p, 1, schema)}{unit})"
            )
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
        unit = f"[{host_unit(p)}] " if host_unit(p) else ""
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
