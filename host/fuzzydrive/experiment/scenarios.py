"""The paper's test paths: the 1 m circle and the 2 m straight line, with a stated start offset.

The paper's tracking error "starts at 0.22 m" (§3.2, Fig. 9b), so every scenario starts the
robot 0.22 m off the path: START_TRAJECTORY's offset fields place the path's origin 220 mm to
the robot's right (``offset_y_mm = -220``, robot frame), heading as the robot's. The same
command runs on a real robot (the firmware lays the path out from its own pose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from fuzzydrive.session.trajectory import TrajectorySpec

#: The paper's initial tracking error [m].
PAPER_START_OFFSET_M = 0.22
#: Speed range the paper tested [m/s].
SPEED_RANGE_M_S = (0.1, 0.5)
DEFAULT_SPEED_M_S = 0.2
SCENARIO_NAMES = ("circle", "line")


@dataclass(frozen=True)
class Scenario:
    """One reference path and its start.

    Attributes
    ----------
    name : str
        ``circle`` or ``line``.
    speed_m_s : float
        Path speed [m/s], 0.1–0.5.
    radius_m : float
        Circle radius [m] (0.5: the paper's 1 m circle).
    length_m : float
        Line length [m].
    laps : int
        Circle laps.
    offset_x_m, offset_y_m : float
        The path's origin relative to the robot at the start, robot frame [m] (+x forward,
        +y left). Default: 0.22 m to the right.
    offset_heading_rad : float
        The path's initial heading relative to the robot's [rad].
    tail_s : float
        Logging after the trajectory ends [s] (not scored).
    """

    name: str
    speed_m_s: float = DEFAULT_SPEED_M_S
    radius_m: float = 0.5
    length_m: float = 2.0
    laps: int = 1
    offset_x_m: float = 0.0
    offset_y_m: float = -PAPER_START_OFFSET_M
    offset_heading_rad: float = 0.0
    tail_s: float = 0.5

    def __post_init__(self) -> None:
        if self.name not in SCENARIO_NAMES:
            raise ValueError(f"unknown scenario {self.name!r}: one of {', '.join(SCENARIO_NAMES)}")
        lo, hi = SPEED_RANGE_M_S
        if not lo - 1e-9 <= self.speed_m_s <= hi + 1e-9:
            raise ValueError(f"speed {self.speed_m_s} m/s outside the paper's {lo}-{hi} m/s")

    @property
    def start_offset_m(self) -> float:
        """Initial distance from the robot to the path's origin [m]."""
        return math.hypot(self.offset_x_m, self.offset_y_m)

    @property
    def duration_s(self) -> float:
        """Nominal duration of the reference [s]."""
        if self.name == "circle":
            return 2.0 * math.pi * self.radius_m * self.laps / self.speed_m_s
        return self.length_m / self.speed_m_s

    def trajectory(self) -> TrajectorySpec:
        """The scenario's path and start offset as a trajectory (counter-clockwise)."""
        return TrajectorySpec(
            kind=self.name,
            speed_m_s=self.speed_m_s,
            radius_m=self.radius_m,
            length_m=self.length_m,
            laps=self.laps,
            offset_x_m=self.offset_x_m,
            offset_y_m=self.offset_y_m,
            offset_heading_rad=self.offset_heading_rad,
        )

    def start_fields(self) -> dict[str, int]:
        """START_TRAJECTORY fields (wire units), the start offset included."""
        return self.trajectory().wire_fields()

    def describe(self) -> str:
        off = f"start {100 * self.start_offset_m:.0f} cm off the path"
        if self.name == "circle":
            return (
                f"circle r = {self.radius_m:g} m ({2 * self.radius_m:g} m diameter), "
                f"{self.laps} lap(s) at {self.speed_m_s:g} m/s, {off}"
            )
        return f"straight line {self.length_m:g} m at {self.speed_m_s:g} m/s, {off}"


def make_scenarios(
    names: str | list[str], speed_m_s: float = DEFAULT_SPEED_M_S, offset_m: float | None = None
) -> list[Scenario]:
    """Scenarios by name (``circle``, ``line``, ``all`` or a comma list).

    Parameters
    ----------
    names : str or list of str
        Which paths.
    speed_m_s : float
        Path speed [m/s].
    offset_m : float, optional
        How far the robot starts to the left of the path [m] (default: the paper's 0.22 m).
    """
    items = names.split(",") if isinstance(names, str) else list(names)
    out: list[Scenario] = []
    for n in items:
        n = n.strip()
        for m in SCENARIO_NAMES if n == "all" else (n,):
            off = PAPER_START_OFFSET_M if offset_m is None else offset_m
            sc = replace(Scenario(m, speed_m_s=speed_m_s), offset_y_m=-off)
            if sc not in out:
                out.append(sc)
    return out
