"""Motor identification recovers a simulated motor's gain and time constant from its encoders."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from fuzzydrive.identification import StepResponse, fit_motor, robot_file_text
from fuzzydrive_sim.plant import Plant, RobotParams, apply_disturbance
from fuzzydrive_sim.robotfile import validate


def steps_of(params: RobotParams, duties: list[int], wheel: int) -> list[StepResponse]:
    """Open-loop steps of one wheel on the plant, read through its encoder (1 s each)."""
    out = []
    for duty in duties:
        pl = Plant(params, np.random.Generator(np.random.PCG64(7)))
        c0 = pl.encoder_counts()[wheel]
        t, a = [], []
        for n in range(1, 51):
            pl.advance(duty if wheel == 0 else 0, duty if wheel == 1 else 0)
            t.append(n * 0.02)
            a.append((pl.encoder_counts()[wheel] - c0) * 2 * math.pi / pl.cpr)
        out.append(StepResponse(duty, np.array(t), np.array(a)))
    return out


DUTIES = [10, 20, 30, 60, 100, 140, 180, 220]


@pytest.mark.parametrize("motor", [{}, {"tau_s": 0.12, "no_load_rpm": 220.0, "gain_right": 0.9}])
def test_gain_and_time_constant_within_5_percent(motor: dict[str, float]) -> None:
    p = apply_disturbance(RobotParams(), "nominal")
    p = replace(p, motor=replace(p.motor, **motor))
    v_full = p.driver.supply_v - p.driver.effective_drop_v
    fits = [fit_motor(steps_of(p, DUTIES, w), v_full) for w in (0, 1)]
    m = p.motor
    k_true = m.no_load_rpm * 2 * math.pi / 60 / (m.rated_voltage_v - m.coulomb_v)
    for fit, gain in zip(fits, (m.gain_left, m.gain_right), strict=True):
        assert fit.k_rad_s_v == pytest.approx(k_true * gain, rel=0.05)
        assert fit.tau_s == pytest.approx(m.tau_s, rel=0.05)
        assert fit.coulomb_v == pytest.approx(m.coulomb_v, abs=0.3)
        assert fit.deadband_duty in (30, 60)  # static 1.2 V = 30.6 duty at 10 V
    text = robot_file_text(
        *fits, name="identified", supply_v=p.driver.supply_v, driver=p.driver.type,
        drop_v=p.driver.effective_drop_v, diameter_mm=85.0, wheelbase_mm=250.0,
        counts_per_rev=360, source="a test",
    )  # fmt: skip
    back = validate(tomllib.loads(text))
    assert back.motor.tau_s == pytest.approx(m.tau_s, rel=0.05)
    assert back.motor.gain_right / back.motor.gain_left == pytest.approx(
        m.gain_right / m.gain_left, rel=0.02
    )


def test_steps_that_never_move_the_wheel_are_refused() -> None:
    p = apply_disturbance(RobotParams(), "nominal")
    with pytest.raises(ValueError, match="0 of 2 steps turned the wheel"):
        fit_motor(steps_of(p, [5, 10], 0), 10.0)
