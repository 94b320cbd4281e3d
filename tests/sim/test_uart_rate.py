"""The simulator's link runs at the UART's rate within the tick, as the robot's does.

The host's bytes of a period are answered while the TX ring drains at the baud rate, and a
tick never sends more than the UART can (``baud/10/50`` bytes). A short burst of requests
that the firmware on the ELF answers in full is answered in full by the simulator too.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT, SCHEMA
from fuzzydrive_sim.pil import build_pil_robot
from fuzzydrive_sim.robot import GROUND_TRUTH_MESSAGE, HostSide, build_robot

from ..firmware.conftest import make
from .helpers import ROOT

#: Seven PARAM_GETs back to back: 49 B in, 161 B of PARAM_VALUE out, more than the 128-B TX
#: ring holds at once, less than the ring plus what the UART sends meanwhile (the ELF answers
#: all seven and loses one of eight).
BURST = 7


def _answers(robot: HostSide, ticks: int = 20) -> tuple[int, int, int]:
    """Send the burst; return (PARAM_VALUE replies, TELEMETRY frames, STATUS dropped_tx)."""
    dec = DEFAULT.decoder()
    robot.take_boot()
    for _ in range(3):
        dec.feed(robot.tick())
    ids = [p.id for p in SCHEMA.params[:BURST]]
    robot.receive(
        b"".join(DEFAULT.encode_frame("PARAM_GET", i, id=pid) for i, pid in enumerate(ids))
    )
    names = [m.name for _ in range(ticks) for m in dec.feed(robot.tick())]
    robot.receive(DEFAULT.encode_frame("STATUS_REQUEST", 99))
    status = [m for _ in range(3) for m in dec.feed(robot.tick()) if m.name == "STATUS"]
    return names.count("PARAM_VALUE"), names.count("TELEMETRY"), int(status[0]["dropped_tx"])


def test_a_burst_is_answered_in_full_by_the_simulator() -> None:
    assert _answers(build_robot(seed=1)) == (BURST, 20, 0)


@pytest.mark.slow
def test_a_burst_is_answered_in_full_by_the_firmware_elf() -> None:
    make("harness")
    make("firmware-elf")
    elf = Path(ROOT / "build" / "firmware" / "firmware.elf")
    assert _answers(build_pil_robot(elf, seed=1)) == (BURST, 20, 0)


@pytest.mark.parametrize("baud", [38400, 115200])
def test_a_tick_sends_no_more_than_the_uart_can(baud: int) -> None:
    robot = build_robot(seed=1, overrides=[f"sim.baud={baud}"])
    budget = baud // 10 // 50
    gt = DEFAULT.wire_size(GROUND_TRUTH_MESSAGE)
    robot.take_boot()
    # a burst of 40 requests: the ring backs up, the line never carries more than its rate
    robot.receive(b"".join(DEFAULT.encode_frame("STATUS_REQUEST", i) for i in range(40)))
    sizes = [len(robot.tick()) - gt for _ in range(100)]
    assert max(sizes) <= budget
    if budget < 128:  # a TX ring fuller than a tick's line: the line is what bounds it
        assert sizes[:3] == [budget] * 3
