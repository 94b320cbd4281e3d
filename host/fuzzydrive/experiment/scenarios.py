"""The experiment's scenarios: the paper's paths, the operating envelope, varied robots.

The paper's test paths are the 1 m circle and the 2 m straight line. The paper's tracking error
"starts at 0.22 m" (§3.2, Fig. 9b), so they start the robot 0.22 m off the path:
START_TRAJECTORY's offset fields place the path's origin 220 mm to the robot's right
(``offset_y_mm = -220``, robot frame), heading as the robot's. The same command runs on a real
robot (the firmware lays the path out from its own pose).

`SCENARIO_SETS` is the one table of named scenario sets (``--scenario NAME``): ``paper`` (the
two paths above), ``envelope`` (a grid of speeds and start poses, `envelope_scenarios`) and
``varied`` (the paper's paths on a robot whose plant parameters are drawn per seed,
`robot_variation`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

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
    label : str
        Name of the cell in a scenario set (e.g. ``envelope-circle-v0.3-y0.50-h45``); empty: the
        path's name. Runs are grouped by `key`.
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
    label: str = ""

    def __post_init__(self) -> None:
        if self.name not in SCENARIO_NAMES:
            raise ValueError(f"unknown scenario {self.name!r}: one of {', '.join(SCENARIO_NAMES)}")
        lo, hi = SPEED_RANGE_M_S
        if not lo - 1e-9 <= self.speed_m_s <= hi + 1e-9:
            raise ValueError(f"speed {self.speed_m_s} m/s outside the paper's {lo}-{hi} m/s")

    @property
    def key(self) -> str:
        """The name the scenario's runs are grouped (and their logs filed) under."""
        return self.label or self.name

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


# ---- the operating envelope ----

#: Envelope grid: path speeds [m/s], lateral start offsets to the right of the path [m],
#: heading offsets [deg] (the path's heading relative to the robot's at the start).
ENVELOPE_SPEEDS_M_S = (0.1, 0.2, 0.3, 0.4, 0.5)
ENVELOPE_OFFSETS_M = (0.0, 0.25, 0.5, 0.75, 1.0)
ENVELOPE_HEADINGS_DEG = (0, 45, 90)
#: Line length of the envelope [m]: 2 m plus twice the start offset, so that a robot starting
#: 1 m off the line has 2 m of it left once it has joined it.
ENVELOPE_LINE_BASE_M = 2.0


@dataclass(frozen=True)
class Cell:
    """One operating point of the envelope: path, speed, start pose."""

    path: str
    speed_m_s: float
    offset_m: float  #: lateral start offset, the path to the robot's right [m]
    heading_deg: int  #: path heading relative to the robot's [deg]

    @property
    def label(self) -> str:
        return (
            f"envelope-{self.path}-v{self.speed_m_s:.1f}-y{self.offset_m:.2f}-h{self.heading_deg:d}"
        )

    def scenario(self) -> Scenario:
        length = ENVELOPE_LINE_BASE_M + 2.0 * self.offset_m
        return Scenario(
            self.path,
            speed_m_s=self.speed_m_s,
            length_m=length,
            offset_y_m=-self.offset_m,
            offset_heading_rad=math.radians(self.heading_deg),
            label=self.label,
        )


#: The tuning scenarios' cells (T1-T4): held out of the envelope's evaluation.
TUNING_CELLS: dict[str, Cell] = {
    "T1": Cell("circle", 0.3, 0.5, 0),
    "T2": Cell("circle", 0.1, 0.25, 45),
    "T3": Cell("line", 0.4, 0.75, 0),
    "T4": Cell("line", 0.2, 0.0, 90),
}


def envelope_cells(include_tuning: bool = False) -> list[Cell]:
    """The envelope grid: both paths x `ENVELOPE_SPEEDS_M_S` x `ENVELOPE_OFFSETS_M` x
    `ENVELOPE_HEADINGS_DEG` (150 cells), without the tuning cells unless asked (146)."""
    held = set(TUNING_CELLS.values())
    grid = [
        Cell(path, v, y, h)
        for path in SCENARIO_NAMES
        for v in ENVELOPE_SPEEDS_M_S
        for y in ENVELOPE_OFFSETS_M
        for h in ENVELOPE_HEADINGS_DEG
    ]
    return [c for c in grid if include_tuning or c not in held]


def cell_of(sc: Scenario) -> Cell | None:
    """The envelope cell of an envelope scenario (None for any other)."""
    if not sc.label.startswith("envelope-"):
        return None
    return Cell(
        sc.name,
        round(sc.speed_m_s, 3),
        round(-sc.offset_y_m, 3),
        round(math.degrees(sc.offset_heading_rad)),
    )


def envelope_scenarios() -> list[Scenario]:
    """The envelope's evaluation scenarios (the tuning cells held out)."""
    return [c.scenario() for c in envelope_cells()]


# ---- varied robots ----

#: Seed stream of the robot variation (independent of the plant's own noise seed).
VARIATION_SEED = 20_251
#: Ranges the varied robot's parameters are drawn from, uniformly and independently per seed:
#: key -> (low, high). The rest is the robot file under the disturbance preset ``all``.
VARIATION_RANGES: dict[str, tuple[float, float]] = {
    "motor.tau_s": (0.04, 0.10),
    "traction.mu": (0.4, 0.9),
    "motor.gain_left": (0.95, 1.05),
    "motor.gain_right": (0.95, 1.05),
    "wheels.diameter_error_left": (-0.01, 0.01),
    "wheels.diameter_error_right": (-0.01, 0.01),
}
VARIED_DISTURBANCE = "all"


def robot_variation(seed: int) -> tuple[str, ...]:
    """The varied robot of ``seed`` as simulator overrides (``section.key=value``).

    Drawn from `VARIATION_RANGES` with ``numpy.random.default_rng([VARIATION_SEED, seed])``:
    the same seed gives the same robot on any machine, and every controller of that seed
    meets the same robot (the comparison stays paired).
    """
    rng = np.random.default_rng([VARIATION_SEED, seed])
    return tuple(
        f"{k}={float(rng.uniform(lo, hi)):.6g}" for k, (lo, hi) in VARIATION_RANGES.items()
    )


def varied_scenarios() -> list[Scenario]:
    """The paper's two paths, as cells of their own (``varied-circle``, ``varied-line``)."""
    return [replace(Scenario(n), label=f"varied-{n}") for n in SCENARIO_NAMES]


# ---- the registry ----


@dataclass(frozen=True)
class ScenarioSet:
    """A named set of scenarios (one ``--scenario`` name).

    Attributes
    ----------
    name : str
    description : str
    scenarios : callable
        ``() -> list of Scenario``.
    disturbances : tuple of str or None
        Presets the set runs under (None: the experiment's ``--disturbance``).
    max_seeds : int or None
        At most this many seeds (None: ``--seeds``).
    variation : callable or None
        ``seed -> overrides``: a robot drawn per seed (None: the robot file as it is).
    """

    name: str
    description: str
    scenarios: Callable[[], list[Scenario]]
    disturbances: tuple[str, ...] | None = None
    max_seeds: int | None = None
    variation: Callable[[int], tuple[str, ...]] | None = None


#: Seeds of the envelope (paired over seeds; 146 cells x 5 controllers x seeds runs).
ENVELOPE_SEEDS = 6


def _paper() -> list[Scenario]:
    return make_scenarios("all")


#: Every scenario set, one line each (``--scenario all`` runs them all).
SCENARIO_SETS: dict[str, ScenarioSet] = {
    s.name: s
    for s in (
        ScenarioSet("paper", "the paper's 1 m circle and 2 m line at 0.2 m/s, 0.22 m off", _paper),
        ScenarioSet(
            "envelope",
            "both paths x 0.1-0.5 m/s x 0-1 m lateral x 0/45/90 deg heading start offset, "
            "tuning cells T1-T4 held out, disturbance all",
            envelope_scenarios,
            disturbances=("all",),
            max_seeds=ENVELOPE_SEEDS,
        ),
        ScenarioSet(
            "varied",
            "the paper's paths on a robot drawn per seed (time constant, friction, motor gains, "
            "wheel diameters), disturbance all",
            varied_scenarios,
            disturbances=(VARIED_DISTURBANCE,),
            variation=robot_variation,
        ),
    )
}


def scenario_set_of(key: str) -> str:
    """The scenario set a scenario key belongs to (``envelope-circle-...`` -> ``envelope``;
    an unlabelled path -> ``paper``)."""
    head = key.split("-", 1)[0]
    return head if head in SCENARIO_SETS and "-" in key else "paper"
