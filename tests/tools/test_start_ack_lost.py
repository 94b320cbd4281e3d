"""A START_TRAJECTORY whose every ACK is lost (`fuzzydrive.tools.run.arm_and_start`).

The robot runs the trajectory from the first START it receives. The host must take the running
trajectory in the telemetry as the answer: repeating the START into a robot whose host_timeout
has meanwhile disarmed it would be refused (not_armed), and arming again would restart the
path from wherever the robot is.
"""

from __future__ import annotations

import time

from fuzzydrive.client import Connection, Received
from fuzzydrive.protocol import DEFAULT
from fuzzydrive.protocol.trajectory import TrajectorySpec
from fuzzydrive.tools.run import arm_and_start

START_ID = DEFAULT.message_def("START_TRAJECTORY").id


def test_a_running_trajectory_answers_a_start_whose_ack_was_lost() -> None:
    with Connection("sim://?seed=1&speed=max") as conn:
        read = conn._read
        starts_sent = 0

        def ack_lost(timeout: float) -> list[Received]:
            return [
                r
                for r in read(timeout)
                if not (r.msg.name == "ACK" and r.msg["msg_id"] == START_ID)
            ]

        write = conn._write

        def counting_write(data: bytes) -> None:
            nonlocal starts_sent
            starts_sent += any(m.name == "START_TRAJECTORY" for m in DEFAULT.decode_frames(data))
            write(data)

        conn._read = ack_lost  # type: ignore[method-assign]
        conn._write = counting_write  # type: ignore[method-assign]
        spec = TrajectorySpec(kind="line", speed_m_s=0.3, length_m=0.6)
        t0 = time.monotonic()
        arm_and_start(conn, spec.wire_fields())
        assert starts_sent == 1, "a START the telemetry shows running was sent again"
        assert time.monotonic() - t0 < 0.25 * 2, "waited for the lost ACK's timeout"
        running = [m for m in conn.poll(0.1) if m.name == "TELEMETRY"]
        assert running and int(running[-1]["traj_state"]) == 1
