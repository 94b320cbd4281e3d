"""A START_TRAJECTORY repeated with its sequence number (its ACK was lost) does not restart."""

from __future__ import annotations

from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive.protocol import Message

from .helpers import IdealPlant, Session, param_id

RUNNING = int(CODEC.enums["TrajectoryState"]["RUNNING"])
LINE = {
    "kind": 1,
    "speed_mm_s": 200,
    "radius_mm": 0,
    "length_mm": 2000,
    "direction": 1,
    "laps": 0,
    "duration_ms": 0,
    "offset_x_mm": 0,
    "offset_y_mm": 0,
    "offset_heading_mrad": 0,
}


def send_seq(s: Session, seq: int, name: str, **fields: int) -> Message:
    s.core.feed(CODEC.encode_frame(name, seq, **fields))
    replies = [m for m in s.read() if m.name in ("ACK", "NACK")]
    assert len(replies) == 1, replies
    assert replies[0]["seq"] == seq
    return replies[0]


def started_line(plant_ticks: int = 25) -> tuple[Session, IdealPlant]:
    s = Session()
    # no host traffic while the path runs: the host timeout (1 s by default) would disarm
    assert send_seq(s, 9, "PARAM_SET", id=param_id("host_timeout"), value=0).name == "ACK"
    s.read()
    plant = IdealPlant(s.core)
    plant.tick()
    assert send_seq(s, 10, "ARM").name == "ACK"
    assert send_seq(s, 11, "START_TRAJECTORY", **LINE).name == "ACK"
    for _ in range(plant_ticks):
        plant.tick()
    return s, plant


def test_a_repeat_is_acked_and_the_path_keeps_its_origin() -> None:
    s, plant = started_line()
    ref_before = s.core.state()["ref_x_mm_q10"]
    assert ref_before > 0
    assert send_seq(s, 11, "START_TRAJECTORY", **LINE).name == "ACK"
    plant.tick()
    after = s.core.state()
    assert after["traj_state"] == RUNNING
    assert after["ref_x_mm_q10"] > ref_before, "the repeat restarted the reference"


def test_a_new_sequence_number_restarts() -> None:
    s, plant = started_line()
    ref_before = s.core.state()["ref_x_mm_q10"]
    assert send_seq(s, 12, "START_TRAJECTORY", **LINE).name == "ACK"
    plant.tick()
    # the new path starts at the current pose: its reference is back near the robot's x
    assert s.core.state()["ref_x_mm_q10"] < ref_before


def test_the_same_number_after_the_window_or_a_disarm_is_a_new_start() -> None:
    s, plant = started_line(plant_ticks=3 * 50 + 1)  # past the 3 s repeat window
    ref_before = s.core.state()["ref_x_mm_q10"]
    assert send_seq(s, 11, "START_TRAJECTORY", **LINE).name == "ACK"
    plant.tick()
    assert s.core.state()["ref_x_mm_q10"] < ref_before

    s, plant = started_line()
    assert send_seq(s, 20, "DISARM").name == "ACK"
    assert send_seq(s, 21, "ARM").name == "ACK"
    assert send_seq(s, 11, "START_TRAJECTORY", **LINE).name == "ACK"
    plant.tick()
    assert s.core.state()["traj_state"] == RUNNING, "after a disarm the same seq starts a new path"
