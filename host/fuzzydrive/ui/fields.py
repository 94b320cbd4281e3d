"""Which telemetry fields the ground station shows, and where: the one table to edit.

Every field is named as ``(message, field)`` of the protocol definition (messages.toml), and
nothing else in the server or the page names a telemetry field: the page gets this table, and
each streamed message's field list, from the server when it connects. When a message is split
or a field renamed, this file is the one edit; `check` (run at start and by the tests) says
which entry no longer exists in the definition.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from fuzzydrive.protocol import SCHEMA, Schema


@dataclass(frozen=True)
class Series:
    """One plotted curve: a field times ``scale`` is the value in ``unit``."""

    field: str
    label: str
    scale: float = 1.0
    message: str = "TELEMETRY"


@dataclass(frozen=True)
class Plot:
    """A time-series panel; all its series come from one message (one time base)."""

    id: str
    title: str
    unit: str
    series: tuple[Series, ...]

    @property
    def message(self) -> str:
        return self.series[0].message


MM = 1e-3  # mm -> m, mrad -> rad, milli -> 1
#: The 50 Hz frame and the slower diagnostic one (every diag_divider ticks, 2 Hz by default).
FAST = "TELEMETRY"
DIAG = "TELEMETRY_DIAG"

#: The time-series panels, in page order.
PLOTS: tuple[Plot, ...] = (
    Plot("lateral", "Lateral error", "m", (Series("e_y_mm", "lateral e_y [m]", MM),)),
    Plot(
        "errors",
        "Along-track, composite and heading errors (diagnostic frame)",
        "m, rad",
        (
            Series("e_x_mm", "along-track e_x [m]", MM, DIAG),
            Series("e_comp_mm", "composite E [m]", MM, DIAG),
            Series("e_theta_mrad", "heading e_θ [rad]", MM, DIAG),
        ),
    ),
    Plot(
        "wheels_cmd",
        "Wheel speeds commanded",
        "m/s",
        (Series("v_cmd_l_mm_s", "left", MM), Series("v_cmd_r_mm_s", "right", MM)),
    ),
    Plot(
        "wheels",
        "Wheel speeds measured (diagnostic frame)",
        "m/s",
        (
            Series("v_meas_l_mm_s", "left", MM, DIAG),
            Series("v_meas_r_mm_s", "right", MM, DIAG),
        ),
    ),
    Plot(
        "pwm",
        "PWM duty (diagnostic frame)",
        "duty/255",
        (Series("pwm_l", "left", 1.0, DIAG), Series("pwm_r", "right", 1.0, DIAG)),
    ),
    Plot(
        "gains",
        "Scheduled gains",
        "Kp, Kd rad/s; Ki rad/s²",
        (Series("kp_milli", "Kp", MM), Series("ki_milli", "Ki", MM), Series("kd_milli", "Kd", MM)),
    ),
    Plot(
        "factors",
        "Fuzzy factors ΔK",
        "× base gain",
        (
            Series("dkp_milli", "ΔKp", MM),
            Series("dki_milli", "ΔKi", MM),
            Series("dkd_milli", "ΔKd", MM),
        ),
    ),
    Plot(
        "exec",
        "Loop execution time (diagnostic frame)",
        "µs",
        (
            Series("exec_us", "tick", 1.0, DIAG),
            Series("exec_max_us", "worst since boot", 1.0, DIAG),
        ),
    ),
)

#: The x-y panel: odometry, reference and (simulator) ground truth, in metres.
PATH: dict[str, tuple[Series, Series]] = {
    "odometry": (Series("x_mm", "x", MM), Series("y_mm", "y", MM)),
    "reference": (Series("ref_x_mm", "x", MM), Series("ref_y_mm", "y", MM)),
    "truth": (
        Series("x_um", "x", 1e-6, "SIM_GROUND_TRUTH"),
        Series("y_um", "y", 1e-6, "SIM_GROUND_TRUTH"),
    ),
}

#: The status bar and the server's safety logic: role -> field. ``state`` is read by the server
#: (disarm on page loss only when armed); the rest are shown as text (enumerations by name).
STATUS: dict[str, Series] = {
    "t": Series("t_ms", "robot time [s]", MM),
    "state": Series("state", "state"),
    "controller": Series("controller", "controller", 1.0, DIAG),
    "inner": Series("inner", "inner loop", 1.0, DIAG),
    "traj_kind": Series("traj_kind", "trajectory", 1.0, DIAG),
    "traj_state": Series("traj_state", "trajectory state"),
    "flags": Series("flags", "flags", 1.0, DIAG),
    "theta": Series("theta_mrad", "heading [rad]", MM),
    "v_left": Series("v_meas_l_mm_s", "left wheel [m/s]", MM, DIAG),
    "v_right": Series("v_meas_r_mm_s", "right wheel [m/s]", MM, DIAG),
    "fault": Series("fault", "fault", 1.0, DIAG),
    "crc_errors": Series("crc_errors", "robot CRC errors", 1.0, DIAG),
    "overruns": Series("overruns", "tick overruns", 1.0, DIAG),
    "dropped_tx": Series("dropped_tx", "robot TX dropped", 1.0, DIAG),
}


def all_series() -> list[Series]:
    out = [s for p in PLOTS for s in p.series]
    out += [s for pair in PATH.values() for s in pair]
    out += list(STATUS.values())
    return out


def streamed_messages(schema: Schema = SCHEMA) -> list[str]:
    """The to-host messages the table reads from (sent to the page as they arrive)."""
    names: list[str] = []
    for s in all_series():
        if s.message not in names:
            names.append(s.message)
    known = {m.name for m in schema.messages if m.direction == "to_host"}
    return [n for n in names if n in known]


def check(schema: Schema = SCHEMA) -> list[str]:
    """Entries of the table that the definition does not have (empty: all good)."""
    problems: list[str] = []
    by_name = {m.name: m for m in schema.messages}
    for s in all_series():
        m = by_name.get(s.message)
        if m is None:
            problems.append(f"{s.message}: no such message")
        elif s.field not in {f.name for f in m.fields}:
            problems.append(f"{s.message}.{s.field}: no such field")
    return sorted(set(problems))


def page_table(schema: Schema = SCHEMA) -> dict[str, Any]:
    """What the page needs to draw: the table, each streamed message's fields and the
    enumerations of its enumerated fields (value -> name)."""
    messages: dict[str, Any] = {}
    for name in streamed_messages(schema):
        m = schema.message(name)
        enums: dict[str, dict[int, str]] = {}
        bits: dict[str, dict[int, str]] = {}
        for f in m.fields:
            if f.enum is not None:
                enums[f.name] = schema.enums[f.enum].by_value()
            elif f.unit.startswith("bits:"):
                e = schema.enums[f.unit.removeprefix("bits:")]
                bits[f.name] = {v.value: v.name for v in e.values}
        messages[name] = {
            "fields": [f.name for f in m.fields],
            "units": [f.unit for f in m.fields],
            "enums": enums,
            "bits": bits,
        }
    return {
        "plots": [
            {"id": p.id, "title": p.title, "unit": p.unit, "message": p.message}
            | {"series": [asdict(s) for s in p.series]}
            for p in PLOTS
        ],
        "path": {k: [asdict(s) for s in v] for k, v in PATH.items()},
        "status": {k: asdict(v) for k, v in STATUS.items()},
        "messages": messages,
    }
