"""POSE_FIX: external poses fused into the odometry, latency-compensated, gated, not ACKed."""

from __future__ import annotations

import math
import struct

import pytest

from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive.protocol import Message

from .helpers import Session, param_id

B16_PER_RAD = 32768 / math.pi


def _session(gain: int | None = None, gate: int | None = None) -> Session:
    s = Session()
    # TELEMETRY_DIAG every tick: the counters are read from it
    assert s.reply("PARAM_SET", id=param_id("diag_divider"), value=1).name == "ACK"
    if gain is not None:
        assert s.reply("PARAM_SET", id=param_id("pose_gain"), value=gain).name == "ACK"
    if gate is not None:
        assert s.reply("PARAM_SET", id=param_id("pose_gate"), value=gate).name == "ACK"
    return s


def _fix(
    s: Session, x_mm: int, y_mm: int, theta_rad: float, *, age_ms: int = 0, flags: int = 0
) -> list[Message]:
    th = round(theta_rad * B16_PER_RAD)
    th = (th + 32768) % 65536 - 32768
    return s.send("POSE_FIX", x_mm=x_mm, y_mm=y_mm, theta_b16=th, age_ms=age_ms, flags=flags)


def _diag(s: Session) -> Message:
    s.core.step(0, 0)
    d = [m for m in s.read() if m.name == "TELEMETRY_DIAG"]
    assert d, "no TELEMETRY_DIAG"
    return d[-1]


def _still(s: Session, n: int) -> None:
    for _ in range(n):
        s.core.step(0, 0)
    s.read()


def test_off_by_default_and_never_acked() -> None:
    s = _session()
    _still(s, 15)
    assert CODEC.schema.param("pose_gain").default == 0
    replies = _fix(s, 500, -300, 0.2)
    assert replies == []  # a stream: no ACK (and nothing to refuse)
    assert s.core.pose() == (0.0, 0.0, 0.0)
    d = _diag(s)
    assert (d["pose_fixes"], d["pose_rejects"]) == (0, 0)


@pytest.mark.parametrize("gain", [1000, 500, 100])
def test_gain_moves_the_pose_that_fraction_of_the_way(gain: int) -> None:
    s = _session(gain=gain)
    _still(s, 15)
    assert _fix(s, 100, -60, 0.1) == []
    x, y, th = s.core.pose()
    g = gain / 1000
    assert x * 1000 == pytest.approx(100 * g, abs=0.05)
    assert y * 1000 == pytest.approx(-60 * g, abs=0.05)
    assert th == pytest.approx(0.1 * g, abs=1e-4)
    assert _diag(s)["pose_fixes"] == 1


def test_correction_is_measured_at_the_fix_time_and_applied_now() -> None:
    """The robot moves 2 mm a tick along x; a fix 5 ticks old that says "3 mm left of where
    you were then" moves the present pose by those 3 mm, not back to where it was."""
    s = _session(gain=1000)
    for k in range(20):
        s.core.set_pose(0.002 * k, 0.0, 0.0)
        s.core.step(0, 0)
    s.read()
    x_now = s.core.pose()[0]
    # the newest entry is tick 19 (x = 38 mm); 5 ticks before it: x = 28 mm
    assert _fix(s, 28, 3, 0.0, age_ms=5 * 20 + 7) == []
    x, y, _ = s.core.pose()
    assert x == pytest.approx(x_now, abs=2e-6)  # along x the fix agreed with the odometry then
    assert y * 1000 == pytest.approx(3.0, abs=0.01)


def test_corrections_are_not_counted_twice_when_latency_exceeds_the_period() -> None:
    s = _session(gain=500)
    _still(s, 15)
    # two fixes of the same true pose, 100 ms old, arriving back to back: both compare with
    # the pose of 5 ticks ago, which the first correction moved along with the present
    _fix(s, 100, 0, 0.0, age_ms=100)
    assert s.core.pose()[0] * 1000 == pytest.approx(50, abs=0.05)
    _fix(s, 100, 0, 0.0, age_ms=100)
    assert s.core.pose()[0] * 1000 == pytest.approx(75, abs=0.6)  # not 100


@pytest.mark.parametrize(
    ("x_mm", "y_mm", "theta"),
    [(300, 0, 0.0), (0, -251, 0.0), (0, 0, 0.6), (0, 0, -0.6)],
)
def test_the_gate_rejects_and_counts_outliers(x_mm: int, y_mm: int, theta: float) -> None:
    s = _session(gain=1000, gate=250)
    _still(s, 15)
    assert _fix(s, x_mm, y_mm, theta) == []
    assert s.core.pose() == (0.0, 0.0, 0.0)
    d = _diag(s)
    assert (d["pose_fixes"], d["pose_rejects"]) == (0, 1)
    _fix(s, 200, -200, 0.45)  # inside the gate: fused
    assert s.core.pose()[0] * 1000 == pytest.approx(200, abs=0.05)
    d = _diag(s)
    assert (d["pose_fixes"], d["pose_rejects"]) == (1, 1)


def test_gate_zero_takes_any_fix() -> None:
    s = _session(gain=1000, gate=0)
    _still(s, 15)
    _fix(s, 3000, -2000, 2.0)
    x, y, th = s.core.pose()
    assert (x, y) == pytest.approx((3.0, -2.0), abs=3e-4)
    assert th == pytest.approx(2.0, abs=1e-3)


def test_reset_adopts_the_fix_whatever_the_gain_and_gate() -> None:
    s = _session(gate=250)  # gain 0: fusion off
    _still(s, 15)
    reset = int(CODEC.schema.enums["PoseFixFlags"].by_name()["reset"])
    _fix(s, 1500, 2200, -math.pi / 2, flags=reset)
    x, y, th = s.core.pose()
    assert (x, y) == pytest.approx((1.5, 2.2), abs=2e-6)
    assert th == pytest.approx(-math.pi / 2, abs=2e-4)
    assert _diag(s)["pose_fixes"] == 1


def _raw_fix(s: Session, age_ms: int, flags: int) -> list[Message]:
    mid = CODEC.message_def("POSE_FIX").id
    payload = struct.pack("<hhhHB", 10, 10, 0, age_ms, flags)
    s.core.feed(CODEC.frame_raw(mid, 7, payload))
    return s.read()


@pytest.mark.parametrize(("age_ms", "flags"), [(240, 0), (60000, 0), (0, 2), (0, 0x81)])
def test_what_the_robot_cannot_use_is_nacked(age_ms: int, flags: int) -> None:
    s = _session(gain=1000)
    _still(s, 15)
    replies = _raw_fix(s, age_ms, flags)
    assert [(m.name, m["code"].name) for m in replies] == [("NACK", "OUT_OF_RANGE")]
    assert s.core.pose() == (0.0, 0.0, 0.0)


def test_the_codec_refuses_an_age_beyond_the_history() -> None:
    with pytest.raises(ValueError, match="age_ms"):
        CODEC.encode_frame("POSE_FIX", 0, x_mm=0, y_mm=0, theta_b16=0, age_ms=240, flags=0)


def test_a_pose_stream_does_not_keep_the_robot_armed() -> None:
    """The host timeout disarms a robot whose host went silent even while a camera streams."""
    s = _session(gain=200)
    assert s.reply("PARAM_SET", id=param_id("host_timeout"), value=200).name == "ACK"
    assert s.reply("ARM").name == "ACK"
    states = []
    for k in range(30):
        if k % 5 == 0:
            _fix(s, 0, 0, 0.0)
        s.core.step(0, 0)
        states.append(s.core.state()["state"])
    assert states[0] == 1 and states[-1] == 0  # armed, then disarmed by the timeout
