"""A reference trajectory in SI units: `TrajectorySpec`.

The one conversion from metres, seconds and radians to the wire fields of START_TRAJECTORY
(millimetres, milliseconds, milliradians), used by ``fuzzydrive run``, the experiments, the
native core's binding, the calibration tools, the ground station, the benchmarks and the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fuzzydrive.protocol.codec import DEFAULT

KINDS = ("line", "circle", "eight", "square")
#: Kinds that run around a circle of ``radius_m``; the others run sides of ``length_m``.
ROUND_KINDS = ("circle", "eight")

#: START_TRAJECTORY field -> (TrajectorySpec attribute, wire units per SI unit, SI unit).
WIRE_FIELDS: dict[str, tuple[str, float, str]] = {
    "speed_mm_s": ("speed_m_s", 1000.0, "m/s"),
    "radius_mm": ("radius_m", 1000.0, "m"),
    "length_mm": ("length_m", 1000.0, "m"),
    "duration_ms": ("duration_s", 1000.0, "s"),
    "offset_x_mm": ("offset_x_m", 1000.0, "m"),
    "offset_y_mm": ("offset_y_m", 1000.0, "m"),
    "offset_heading_mrad": ("offset_heading_rad", 1000.0, "rad"),
}


#: TrajectorySpec attribute -> (the units a person gives it in, per SI unit; that unit): SI but
#: for the heading offset, in degrees (the CLI's options and the ground station's entries).
USER_UNITS: dict[str, tuple[float, str]] = {
    "speed_m_s": (1.0, "m/s"),
    "radius_m": (1.0, "m"),
    "length_m": (1.0, "m"),
    "laps": (1.0, ""),
    "duration_s": (1.0, "s"),
    "offset_x_m": (1.0, "m"),
    "offset_y_m": (1.0, "m"),
    "offset_heading_rad": (180.0 / math.pi, "deg"),
}


class TrajectoryError(ValueError):
    """A trajectory the robot cannot run.

    ``attribute`` names the offending `TrajectorySpec` field (or None); ``bounds`` is its
    allowed range in SI units when the definition's range was exceeded.
    """

    def __init__(
        self,
        message: str,
        attribute: str | None = None,
        bounds: tuple[float, float] | None = None,
    ) -> None:
        super().__init__(message)
        self.attribute = attribute
        self.bounds = bounds

    def allowed(self) -> str | None:
        """The allowed range in `USER_UNITS` (``"-2..2 m/s"``), or None if not a range error."""
        if self.bounds is None or self.attribute not in USER_UNITS:
            return None
        per, unit = USER_UNITS[self.attribute]
        lo, hi = self.bounds
        return f"{lo * per:g}..{hi * per:g} {unit}"


@dataclass(frozen=True)
class TrajectorySpec:
    """A reference path for the robot, in SI units.

    Attributes
    ----------
    kind : str
        ``line``, ``circle``, ``eight`` or ``square`` (sides of ``length_m``, turns in place
        at the corners: UMBmark).
    speed_m_s : float
        Path speed [m/s], > 0.
    radius_m : float
        Circle / eight radius [m] (ignored for a line and a square).
    length_m : float
        Line length [m], 0: unlimited; a square's side [m].
    direction : int
        +1 counter-clockwise (left), -1 clockwise.
    laps : int
        Circle / eight laps, 0..255; 0: unlimited.
    duration_s : float or None
        Stop after this time [s]; None: when the path ends.
    offset_x_m, offset_y_m : float
        The path's origin relative to the robot at the start, robot frame [m] (+x ahead, +y
        left): ``offset_y_m = -0.22`` starts the robot 22 cm left of the path.
    offset_heading_rad : float
        The path's heading relative to the robot's at the start [rad].

    Examples
    --------
    >>> TrajectorySpec("circle", 0.2, radius_m=0.5, laps=1).wire_fields()["radius_mm"]
    500
    """

    kind: str
    speed_m_s: float
    radius_m: float = 0.0
    length_m: float = 0.0
    direction: int = 1
    laps: int = 1
    duration_s: float | None = None
    offset_x_m: float = 0.0
    offset_y_m: float = 0.0
    offset_heading_rad: float = 0.0

    def check(self) -> None:
        """Raise `TrajectoryError` unless the robot can run it (the definition's ranges)."""
        if self.kind not in KINDS:
            raise TrajectoryError(f"unknown trajectory {self.kind!r}: one of {', '.join(KINDS)}")
        if not self.speed_m_s > 0:
            raise TrajectoryError("speed must be > 0 [m/s]", "speed_m_s")
        if self.kind in ROUND_KINDS and not self.radius_m > 0:
            raise TrajectoryError("radius must be > 0 [m]", "radius_m")
        if not 0 <= self.laps <= 255:
            raise TrajectoryError("laps must be 0..255", "laps")
        if self.direction not in (-1, 1):
            raise TrajectoryError("direction must be +1 (ccw) or -1 (cw)", "direction")
        fields = self._fields()
        mdef = DEFAULT.message_def("START_TRAJECTORY")
        for f in mdef.fields:
            if f.name in WIRE_FIELDS and not f.lo <= fields[f.name] <= f.hi:
                attr, per, unit = WIRE_FIELDS[f.name]
                lo, hi = f.lo / per, f.hi / per
                raise TrajectoryError(
                    f"{attr} = {getattr(self, attr)}: allowed {lo:g}..{hi:g} {unit}",
                    attr,
                    (lo, hi),
                )

    def _fields(self) -> dict[str, int]:
        line = self.kind == "line"
        round_kind = self.kind in ROUND_KINDS
        kind = DEFAULT.enums["TrajectoryKind"][self.kind.upper()] if self.kind in KINDS else 0
        return {
            "kind": int(kind),
            "speed_mm_s": round(self.speed_m_s * 1000),
            "radius_mm": round(self.radius_m * 1000) if round_kind else 0,
            "length_mm": 0 if round_kind else round(self.length_m * 1000),
            "direction": int(self.direction),
            "laps": 0 if line else int(self.laps),
            "duration_ms": round(self.duration_s * 1000) if self.duration_s else 0,
            "offset_x_mm": round(self.offset_x_m * 1000),
            "offset_y_mm": round(self.offset_y_m * 1000),
            "offset_heading_mrad": round(self.offset_heading_rad * 1000),
        }

    def wire_fields(self) -> dict[str, int]:
        """The START_TRAJECTORY fields (wire units); `TrajectoryError` if it cannot run."""
        self.check()
        return self._fields()

    @property
    def nominal_duration_s(self) -> float:
        """How long the reference takes [s] (``duration_s`` when it is shorter; inf if none).

        A square's is its sides' travel only (its turns in place add to it)."""
        if self.kind == "line":
            t = self.length_m / self.speed_m_s if self.length_m > 0 else math.inf
        elif self.kind == "square":
            t = 4.0 * self.length_m * self.laps / self.speed_m_s if self.laps else math.inf
        else:
            lap = 2.0 * math.pi * self.radius_m * (2 if self.kind == "eight" else 1)
            t = lap * self.laps / self.speed_m_s if self.laps else math.inf
        return min(t, self.duration_s) if self.duration_s else t
