"""The simulator's overhead camera: POSE_FIX frames from the ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzydrive.client import Connection
from fuzzydrive.client.params import lookup
from fuzzydrive_sim import cli as sim_cli
from fuzzydrive_sim.camera import Camera, PoseFeedback, parse_pose_feedback
from fuzzydrive_sim.protocol_sim import parse_sim_url
from fuzzydrive_sim.robot import build_robot

from .helpers import CODEC, circle_commands, decode, frame, named


def _frames(cam: Camera, seconds: float, pose=(1.0, -0.5, 0.3)) -> list[tuple[float, dict]]:
    out = []
    for k in range(round(seconds * 50)):
        t = k * 0.02
        for m in CODEC.decode_frames(cam.arrived(t)):
            out.append((t, m.fields))
        cam.capture(t, pose)
    return out


def test_parse_and_its_errors() -> None:
    fb = parse_pose_feedback("10,0.005,0.075")
    assert (fb.rate_hz, fb.noise_m, fb.latency_s) == (10, 0.005, 0.075)
    assert fb.jitter == pytest.approx(0.025)
    assert parse_pose_feedback("5, 0.01, 0.1, 0.02").jitter == 0.02
    assert fb.spec() == "10,0.005,0.075"
    for bad, why in [
        ("10,0.005", "expected rate_hz"),
        ("a,b,c", "not numbers"),
        ("0,0.005,0.075", "rate"),
        ("10,-1,0.075", "noise"),
        ("10,0.005,0.2,0.1", "exceeds"),
        ("10,0.005,0.05,0.06", "jitter"),
        ("nan,0.005,0.075", "rate"),
    ]:
        with pytest.raises(ValueError, match=why):
            parse_pose_feedback(bad)


def test_rate_latency_and_noise() -> None:
    cam = Camera(PoseFeedback(10, 0.005, 0.075), seed=3, period_ms=20)
    got = _frames(cam, 60.0)
    assert len(got) == pytest.approx(600, abs=2)  # 10 Hz
    ages = np.array([f["age_ms"] for _, f in got])
    assert ages.min() >= 50 and ages.max() <= 100 and 70 < ages.mean() < 80
    x = np.array([f["x_mm"] for _, f in got])
    y = np.array([f["y_mm"] for _, f in got])
    th = np.array([f["theta_b16"] for _, f in got]) * math.pi / 32768
    assert x.mean() == pytest.approx(1000, abs=1) and y.mean() == pytest.approx(-500, abs=1)
    assert x.std() == pytest.approx(5, rel=0.15) and y.std() == pytest.approx(5, rel=0.15)
    assert th.mean() == pytest.approx(0.3, abs=0.003)
    assert th.std() == pytest.approx(0.005 / 0.25, rel=0.15)


def test_a_frame_arrives_no_earlier_than_its_latency() -> None:
    cam = Camera(PoseFeedback(10, 0.0, 0.075), seed=1, period_ms=20)
    captures = []
    for k in range(100):
        t = k * 0.02
        for m in CODEC.decode_frames(cam.arrived(t)):
            cap = captures.pop(0)
            assert t - cap >= m["age_ms"] / 1000 - 0.0005  # delivered at or after arrival
            assert t - cap < m["age_ms"] / 1000 + 0.0205  # at the first tick after it
        before = cam._next_capture
        cam.capture(t, (0.0, 0.0, 0.0))
        if cam._next_capture != before:
            captures.append(t)


def test_seeded_and_independent_of_the_plant() -> None:
    a = _frames(Camera(PoseFeedback(), seed=5, period_ms=20), 2.0)
    b = _frames(Camera(PoseFeedback(), seed=5, period_ms=20), 2.0)
    c = _frames(Camera(PoseFeedback(), seed=6, period_ms=20), 2.0)
    assert a == b and a != c
    # with fusion off (pose_gain 0) the camera changes nothing the plant does
    fb = PoseFeedback()
    runs = []
    for cam in (None, fb):
        r = build_robot(seed=2, disturbance="all", pose_feedback=cam)
        r.take_boot()
        r.receive(circle_commands())
        out = r.run(3.0)
        runs.append([m.fields for m in named(decode(out), "SIM_GROUND_TRUTH")])
    assert runs[0] == runs[1]


def test_the_robot_fuses_the_camera() -> None:
    r = build_robot(seed=1, disturbance="odobias", pose_feedback=PoseFeedback())
    r.take_boot()
    r.receive(frame("PARAM_SET", id=CODEC.schema.param("pose_gain").id, value=200))
    diags = named(decode(r.run(2.02)), "TELEMETRY_DIAG")  # the last one at 2.0 s
    assert r.camera is not None and r.camera.sent == 20  # 10 Hz, the first after 75 ms
    assert diags[-1]["pose_fixes"] == 20 and diags[-1]["pose_rejects"] == 0  # each fused


def test_url_and_cli_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert parse_sim_url("sim://?pose=10,0.005,0.075")["pose"] == PoseFeedback(10, 0.005, 0.075)
    assert parse_sim_url("sim://")["pose"] is None
    with pytest.raises(ValueError, match="sim:// URL: pose feedback"):
        parse_sim_url("sim://?pose=10")
    with pytest.raises(SystemExit) as exc:
        sim_cli.main(["--pose-feedback", "10,x,1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--pose-feedback" in err and "not numbers" in err


def test_client_send_pose() -> None:
    """Connection.send_pose, as a camera client uses it (docs/host-tools.md)."""
    with Connection("sim://?seed=1&speed=max") as robot:
        robot.param_set(lookup("pose_gain").id, 500)
        robot.send_pose(1.2, -0.4, math.pi, 0.05, reset=True)  # adopted: gain 1, no gate
        robot.send_pose(1.3, -0.4, math.pi, 0.05)  # half of 10 cm
        for _ in range(10):  # the frames already on their way were sent before the fixes
            t = robot.telemetry()
            if t["x_mm"] != 0:
                break
        assert (t["x_mm"], t["y_mm"]) == (1250, -400)
        assert abs(t["theta_mrad"]) == 3142
        with pytest.raises(ValueError, match="age_ms"):
            robot.send_pose(0, 0, 0, 0.3)
        with pytest.raises(ValueError, match="finite"):
            robot.send_pose(math.nan, 0, 0)
