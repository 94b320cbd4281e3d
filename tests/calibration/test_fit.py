"""The calibration fits recover known wheel and wheelbase errors from synthetic runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzydrive.calibration import SquareRun, fit_straight, fit_umbmark, replay

B = 0.25  # believed wheelbase [m]


def believed_square(side_m: float, ccw: bool, per_tick_m: float = 0.004) -> np.ndarray:
    """Odometry poses of a perfect square as the robot believes it drove it (turns in place)."""
    poses = [(0.0, 0.0, 0.0)]
    x, y, th = poses[0]
    turn = math.pi / 2 if ccw else -math.pi / 2
    for _ in range(4):
        for _ in range(round(side_m / per_tick_m)):
            x, y = x + per_tick_m * math.cos(th), y + per_tick_m * math.sin(th)
            poses.append((x, y, th))
        for _ in range(40):
            th += turn / 40
            poses.append((x, y, th))
    return np.array(poses)


def runs_for(e_l: float, e_r: float, e_b: float, n: int = 3) -> list[SquareRun]:
    out = []
    for ccw in [True] * n + [False] * n:
        odo = believed_square(2.0, ccw)
        run = SquareRun(odo, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        end = replay(run, B, e_l, e_r, e_b)
        out.append(SquareRun(odo, (0.0, 0.0, 0.0), (*end, 0.0)))
    return out


@pytest.mark.parametrize(
    ("e_l", "e_r", "e_b"),
    [(1.005, 0.995, 1.02), (0.99, 1.01, 0.98), (1.0, 1.0, 1.0), (1.002, 1.008, 1.03)],
)
def test_umbmark_recovers_the_ratio_and_the_wheelbase(e_l: float, e_r: float, e_b: float) -> None:
    runs = runs_for(e_l, e_r, e_b)
    c = fit_umbmark(runs, B, scale=(e_l + e_r) / 2)
    assert c.e_right / c.e_left == pytest.approx(e_r / e_l, abs=1e-6)
    assert c.e_wheelbase == pytest.approx(e_b, abs=1e-6)
    assert max(c.return_errors_after) < 1e-6
    if (e_l, e_r, e_b) != (1.0, 1.0, 1.0):
        assert min(c.return_errors_before) > 0.01  # centimetres before
    new = c.apply(1.0, 1.0, 1.0)
    assert new == pytest.approx((e_l, e_r, e_b), abs=1e-6)


def test_umbmark_needs_both_directions_and_poses() -> None:
    with pytest.raises(ValueError, match="both directions"):
        fit_umbmark(runs_for(1.0, 1.0, 1.0, n=0), B)
    with pytest.raises(ValueError, match="two odometry poses"):
        fit_umbmark([SquareRun(np.zeros((1, 3)), (0, 0, 0), (0, 0, 0))] * 2, B)


def test_straight_scale_and_its_sanity_limits() -> None:
    assert fit_straight(2.0, 2.02) == pytest.approx(1.01)
    with pytest.raises(ValueError, match=r"outside 0\.9\.\.1\.1"):
        fit_straight(2.0, 2.5)
    with pytest.raises(ValueError, match="positive"):
        fit_straight(2.0, float("nan"))
