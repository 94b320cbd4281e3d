"""Robot files (TOML): load and validate the simulated robot's parameters.

A robot file has the sections of :class:`~fuzzydrive_sim.plant.RobotParams` (``motor``,
``driver``, ``wheels``, ``encoder``, ``slip``, ``traction``, ``wiring``, ``sim``) and an optional
top-level ``name``; every key is optional (missing keys keep the paper robot's defaults).
Unknown sections or keys, wrong types and out-of-range values are refused with a
:class:`RobotFileError` naming the key, e.g. ``motor.tau_s = -1.0: must be in (0, 10] s``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final

from fuzzydrive_sim.plant import DRIVER_DROP_V, RobotParams
from fuzzydrive_sim.resources import robot_file


class RobotFileError(ValueError):
    """A robot file (or a parameter override) is invalid; the message names the key."""


@dataclass(frozen=True)
class _Rule:
    kind: type  # float, int, bool or str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""
    choices: tuple[Any, ...] = ()
    optional: bool = False  # None allowed (TOML: key absent)

    def describe(self) -> str:
        if self.choices:
            return "must be one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        br = "(" if self.lo_open else "["
        return f"must be in {br}{lo}, {hi}] {self.unit}".rstrip()


F, N, B, S = float, int, bool, str
#: The firmware's encoder_cpr is a u16.
FIRMWARE_CPR_MAX: Final = 65535

#: section -> key -> rule. Ranges are physical sanity limits, not the paper's values; the
#: geometry the firmware is configured with (wheel diameter, wheelbase, counts per revolution)
#: is limited to the firmware's own parameter ranges (messages.toml).
RULES: Final[dict[str, dict[str, _Rule]]] = {
    "motor": {
        "rated_voltage_v": _Rule(F, 0, 60, True, "V"),
        "no_load_rpm": _Rule(F, 0, 20000, True, "rev/min"),
        "tau_s": _Rule(F, 0, 10, True, "s"),
        "coulomb_v": _Rule(F, 0, 30, False, "V"),
        "static_v": _Rule(F, 0, 30, False, "V"),
        "gain_left": _Rule(F, 0.5, 1.5, False, ""),
        "gain_right": _Rule(F, 0.5, 1.5, False, ""),
        "noise_v": _Rule(F, 0, 5, False, "V"),
    },
    "driver": {
        "type": _Rule(S, choices=tuple(DRIVER_DROP_V)),
        "supply_v": _Rule(F, 0, 60, True, "V"),
        "drop_v": _Rule(F, 0, 10, False, "V", optional=True),
        "deadband_duty": _Rule(N, 0, 254, False, "duty/255"),
    },
    "wheels": {
        "diameter_mm": _Rule(F, 20, 300, False, "mm"),  # firmware wheel_diameter
        "wheelbase_mm": _Rule(F, 50, 1000, False, "mm"),  # firmware wheelbase
        "diameter_error_left": _Rule(F, -0.2, 0.2, False, ""),
        "diameter_error_right": _Rule(F, -0.2, 0.2, False, ""),
        "wheelbase_error": _Rule(F, -0.2, 0.2, False, ""),
    },
    "encoder": {
        "ppr": _Rule(N, 1, 100000, False, "pulse/rev"),
        "decoding": _Rule(N, choices=(1, 2, 4)),
        "random_phase": _Rule(B),
    },
    "slip": {
        "longitudinal_mean": _Rule(F, 0, 0.5, False, ""),
        "longitudinal_std": _Rule(F, 0, 0.5, False, ""),
        "correlation_s": _Rule(F, 0, 100, False, "s"),
        "lateral_gain_s": _Rule(F, 0, 1, False, "s"),
        "lateral_noise_mm_s": _Rule(F, 0, 1000, False, "mm/s"),
    },
    "traction": {
        "enabled": _Rule(B),
        "mu": _Rule(F, 0, 3, True, ""),
        "mass_kg": _Rule(F, 0, 500, True, "kg"),
        "drive_weight_fraction": _Rule(F, 0, 1, True, ""),
        "yaw_inertia_kg_m2": _Rule(F, 0, 100, True, "kg m^2"),
    },
    "wiring": {
        key: _Rule(B)
        for key in (
            "motors_swapped",
            "motor_left_reversed",
            "motor_right_reversed",
            "encoders_swapped",
            "encoder_left_reversed",
            "encoder_right_reversed",
            "encoder_left_dead",
            "encoder_right_dead",
        )
    },
    "sim": {
        "physics_hz": _Rule(N, 1000, 100000, False, "Hz"),
        "loop_hz": _Rule(N, choices=(50,)),
        "baud": _Rule(N, 0, 10_000_000, False, "bit/s (0 = unlimited)"),
        "ground_truth": _Rule(B),
    },
}


def _check_value(key: str, rule: _Rule, value: Any) -> Any:
    if value is None and rule.optional:
        return None
    if rule.kind is F:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RobotFileError(f"{key} = {value!r}: expected a number")
        value = float(value)
        if not math.isfinite(value):
            raise RobotFileError(f"{key} = {value!r}: must be finite")
    elif rule.kind is N:
        if isinstance(value, bool) or not isinstance(value, int):
            raise RobotFileError(f"{key} = {value!r}: expected an integer")
    elif rule.kind is B:
        if not isinstance(value, bool):
            raise RobotFileError(f"{key} = {value!r}: expected true or false")
    elif rule.kind is S and not isinstance(value, str):
        raise RobotFileError(f"{key} = {value!r}: expected a string")
    if rule.choices:
        if value not in rule.choices:
            raise RobotFileError(f"{key} = {value!r}: {rule.describe()}")
        return value
    if rule.lo is not None and (value < rule.lo or (rule.lo_open and value == rule.lo)):
        raise RobotFileError(f"{key} = {value!r}: {rule.describe()}")
    if rule.hi is not None and value > rule.hi:
        raise RobotFileError(f"{key} = {value!r}: {rule.describe()}")
    return value


def validate(data: dict[str, Any], base: RobotParams | None = None) -> RobotParams:
    """Robot parameters from a parsed robot file (``{section: {key: value}}``).

    Parameters
    ----------
    data : dict
        Parsed TOML.
    base : RobotParams, optional
        Values for the keys ``data`` leaves out (default: the paper robot).

    Raises
    ------
    RobotFileError
        Unknown section/key, wrong type, out-of-range value, or inconsistent values.
    """
    base = base if base is not None else RobotParams()
    updates: dict[str, dict[str, Any]] = {}
    name = base.name
    for section, vals in data.items():
        if section == "name":
            if not isinstance(vals, str):
                raise RobotFileError(f"name = {vals!r}: expected a string")
            name = vals
            continue
        if section not in RULES:
            known = ", ".join(["name", *RULES])
            raise RobotFileError(f"unknown section [{section}]; known: {known}")
        if not isinstance(vals, dict):
            raise RobotFileError(f"{section} must be a table ([{section}])")
        rules = RULES[section]
        for key, value in vals.items():
            if key not in rules:
                raise RobotFileError(
                    f"unknown key {section}.{key}; known in [{section}]: {', '.join(rules)}"
                )
            updates.setdefault(section, {})[key] = _check_value(
                f"{section}.{key}", rules[key], value
            )
    params = replace(base.with_updates(updates), name=name)
    _check_consistency(params)
    return params


def _check_consistency(p: RobotParams) -> None:
    m = p.motor
    if m.static_v < m.coulomb_v:
        raise RobotFileError(
            f"motor.static_v = {m.static_v:g} V must be >= motor.coulomb_v = {m.coulomb_v:g} V"
        )
    if m.coulomb_v >= m.rated_voltage_v:
        raise RobotFileError("motor.coulomb_v must be below motor.rated_voltage_v")
    if p.driver.effective_drop_v >= p.driver.supply_v:
        raise RobotFileError("driver.drop_v must be below driver.supply_v")
    cpr = p.encoder.counts_per_rev
    if cpr > FIRMWARE_CPR_MAX:
        raise RobotFileError(
            f"encoder.ppr x encoder.decoding = {cpr} counts/rev: the firmware's encoder_cpr "
            f"takes at most {FIRMWARE_CPR_MAX}"
        )
    if p.sim.physics_hz % p.sim.loop_hz:
        raise RobotFileError(
            f"sim.physics_hz = {p.sim.physics_hz} must be a multiple of sim.loop_hz = "
            f"{p.sim.loop_hz}"
        )


def default_robot_path() -> Path | None:
    """The default robot file, packaged as ``fuzzydrive_sim/data/robots/default.toml``.

    None if it is missing; the built-in defaults are the same robot.
    """
    here = robot_file("default.toml")
    return here if here.is_file() else None


def load_robot(path: str | Path | None = None) -> RobotParams:
    """Load and validate a robot file (None: the default robot).

    Raises
    ------
    RobotFileError
        Unreadable file, TOML syntax error or invalid content (the message starts with the path).
    """
    if path is None:
        found = default_robot_path()
        if found is None:
            return RobotParams()
        path = found
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RobotFileError(f"{p}: cannot read: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"{p}: {exc}") from exc
    try:
        return validate(data)
    except RobotFileError as exc:
        raise RobotFileError(f"{p}: {exc}") from exc


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value in TOML syntax) into (section, key, value).

    Raises
    ------
    RobotFileError
        Malformed text (the value is validated by :func:`validate`).
    """
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise RobotFileError(f"override {text!r}: expected section.key=value")
    lhs, rhs = text.split("=", 1)
    section, key = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return section, key, value
