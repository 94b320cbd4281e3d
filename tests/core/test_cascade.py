"""The cascade (docs/control-law.md) closes a 22 cm start offset on the 1 m circle (R 0.5 m,
0.2 m/s) with an ideal plant, in every outer-loop mode; and the inner loop tracks wheel speed on
a motor model."""

from __future__ import annotations

import itertools
import math

import pytest

from fuzzydrive.native import Core
from fuzzydrive.protocol.trajectory import TrajectorySpec

from .helpers import IdealPlant, param_id

MODES = {"pid": 0, "flc": 1, "hybrid": 2}


def _circle_run(mode: str, seconds: float = 30.0) -> tuple[list[float], list[dict[str, int]]]:
    core = Core()
    assert core.param_set(param_id("controller_mode"), MODES[mode]) == 0
    assert core.param_set(param_id("host_timeout"), 0) == 0  # on purpose: no host sends frames
    assert core.arm()
    plant = IdealPlant(core)
    plant.tick()
    core.start(TrajectorySpec("circle", 0.2, radius_m=0.5, laps=0))  # endless 1 m circle
    core.set_pose(0.0, -0.22, 0.0)  # 22 cm outside the circle (path to the left)
    errs, states = [], []
    for _ in range(int(seconds * 50)):
        s = plant.tick()
        errs.append(math.hypot(s["ex_mm_q10"], s["ey_mm_q10"]) / 1024)
        states.append(s)
    return errs, states


@pytest.mark.parametrize("mode", ["pid", "hybrid", "flc"])
def test_closes_22cm_offset(mode: str) -> None:
    errs, states = _circle_run(mode)
    assert 215 < errs[0] < 225
    after = errs[15 * 50 :]  # after the transient
    assert max(after) < 20.0  # mm
    assert sum(after) / len(after) < 5.0
    assert all(abs(s["omega_cmd_rad_s_q15"]) <= 3 * 32768 for s in states)


def test_hybrid_schedules_gains() -> None:
    _, states = _circle_run("hybrid", seconds=3.0)
    kp = {s["kp_q12"] for s in states}
    assert len(kp) > 10  # the gains move with (e, e')
    first = states[0]
    assert first["fkp_q13"] != 8192 and first["kp_q12"] != round(2.0 * 4096)


def test_pid_uses_fixed_gains() -> None:
    _, states = _circle_run("pid", seconds=2.0)
    # K_p, K_d are held Q10 (exported Q12), K_i as K_i T per tick in Q16: 0.5 rad/s^2 reads
    # round(0.5 * 65536 / 50) = 655 -> 655 * 50 / 16 in Q12 (0.4995)
    ki_q12 = (round(0.5 * 65536 / 50) * 25) >> 3
    assert {(s["kp_q12"], s["ki_q12"], s["kd_q12"]) for s in states} == {(8192, ki_q12, 4096)}


def test_omega_rate_limit() -> None:
    _, states = _circle_run("pid", seconds=3.0)
    # default omega_rate_max 20 rad/s^2: 0.4 rad/s a tick, rounded to Q10 (exported Q15)
    step_max = round(20000 * 1024 / 1000 / 50) * 32
    ws = [s["omega_cmd_rad_s_q15"] for s in states]
    assert max(abs(b - a) for a, b in itertools.pairwise(ws)) <= step_max + 1


class MotorPlant:
    """First-order DC motor + wheel: v_ss = sign(d) * max(0, |d| - deadband) * v_per_duty."""

    def __init__(self, core: Core, deadband: float = 25, v_per_duty: float = 1560 / 255) -> None:
        self.core, self.deadband, self.kv = core, deadband, v_per_duty
        self.v = [0.0, 0.0]
        self.pos = [0.0, 0.0]
        self.pwm = (0, 0)

    def tick(self) -> dict[str, int]:
        mm = math.pi * 85 / 360
        self.pwm = self.core.step(*(math.floor(p / mm) for p in self.pos))
        for i, d in enumerate(self.pwm):
            vss = math.copysign(max(0.0, abs(d) - self.deadband) * self.kv, d)
            self.v[i] += (vss - self.v[i]) * (1 - math.exp(-0.02 / 0.08))
            self.pos[i] += self.v[i] * 0.02
        return self.core.state()


@pytest.mark.parametrize("inner", [0, 1])
def test_inner_loop_tracks_wheel_speed(inner: int) -> None:
    core = Core()
    assert core.param_set(param_id("inner_mode"), inner) == 0
    assert core.param_set(param_id("twist_timeout"), 10000) == 0
    assert core.param_set(param_id("host_timeout"), 0) == 0  # on purpose: no host sends frames
    core.arm()
    plant = MotorPlant(core, v_per_duty=1.2 * 1560 / 255)  # 20 % off the feed-forward model
    plant.tick()
    core.start_trajectory(4, speed_mm_s=0)
    core.twist(250, 0)
    for _ in range(250):
        plant.tick()
    speeds = []
    for _ in range(100):
        plant.tick()
        speeds.append(sum(plant.v) / 2)
    assert abs(sum(speeds) / len(speeds) - 250) < (8 if inner == 0 else 25)
