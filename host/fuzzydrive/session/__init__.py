"""Sessions with a robot, for any tool or script: recording telemetry to a log file, reading
logs back, trajectories in SI units, leaving the robot disarmed.

Layered on `fuzzydrive.client` (the link); the command-line tools and the experiments build on
this package.
"""

from fuzzydrive.session.logfile import LogMeta, LogWriteError, LogWriter, read_log, robot_time_s
from fuzzydrive.session.recorder import KEEPALIVE_S, Recorder, print_summary, record
from fuzzydrive.session.safety import safe_disarm
from fuzzydrive.session.trajectory import TrajectoryError, TrajectorySpec, TrajectoryWatch

__all__ = [
    "KEEPALIVE_S",
    "LogMeta",
    "LogWriteError",
    "LogWriter",
    "Recorder",
    "TrajectoryError",
    "TrajectorySpec",
    "TrajectoryWatch",
    "print_summary",
    "read_log",
    "record",
    "robot_time_s",
    "safe_disarm",
]
