"""`fuzzydrive run` through a link that drops and corrupts 1 % of the bytes each way.

The proxy is :class:`fuzzydrive_sim.faults.FaultyLink`, a real pty in front of the simulator's
pty. At these rates about one command or reply in six is lost: a run starts and completes only
because commands are repeated (same frame, same sequence number) until answered, the robot
takes a repeated START_TRAJECTORY as the one it already runs, and a robot that its host_timeout
disarmed between ARM and START_TRAJECTORY is armed again. The 20-attempt figure is
``bench/bench_noisy_link.py``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive.tools.logfile import read_log
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot

pytestmark = pytest.mark.slow  # whole runs in real time through a fault-injecting proxy

faults = pytest.importorskip("fuzzydrive_sim.faults")


# Seeds whose first fault toward the robot hits one of the first frames the run sends (byte 6,
# 4 and 1 of that direction), so that at least one command has to be repeated.
@pytest.mark.parametrize("fault_seed", [1, 4, 7])
def test_run_starts_and_completes_on_a_noisy_link(tmp_path: Path, fault_seed: int) -> None:
    received: list[Message] = []
    out = tmp_path / "line.csv"
    with (
        # in real time, as a robot: its host_timeout (1 s) is 1 s of the host's time too (at
        # 2x it was 0.5 s of wall time, which a host stalled by a loaded machine can exceed)
        SimBot(link=tmp_path / "robot", speed=1.0, on_frame=received.append) as bot,
        faults.FaultyLink(
            str(bot.link), tmp_path / "noisy", drop=0.01, corrupt=0.01, seed=fault_seed
        ) as proxy,
    ):
        rc = run_cli(
            [
                "run",
                "--port",
                proxy.path,
                "-t",
                "line",
                "--length",
                "0.6",
                "--speed",
                "0.3",
                "-o",
                str(out),
                "-q",
            ]
        )
        assert proxy.error is None, proxy.error
        assert proxy.to_robot.dropped + proxy.to_robot.corrupted > 0, "no fault was injected"
        assert proxy.to_host.dropped + proxy.to_host.corrupted > 0
    assert rc == 0
    assert any(m.name == "START_TRAJECTORY" for m in received)
    assert bot.core_state()["state"] == 0, "the run must end disarmed"
    cols, _meta = read_log(out)
    running = cols["traj_state"] == int(DEFAULT.enums["TrajectoryState"]["RUNNING"])
    assert running.any(), "the log shows no running trajectory"
    assert cols["x_mm"].max() > 400, "the robot did not drive the line"
    # started once: a repeated START that restarted the path would set its reference back
    ref = cols["ref_x_mm"][running]
    assert (ref[1:] >= ref[:-1] - 1).all(), "the reference went back: the path was restarted"
