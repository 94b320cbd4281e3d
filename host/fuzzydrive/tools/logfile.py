"""Former home of `fuzzydrive.session.logfile` (kept so that older imports work)."""

from fuzzydrive.session.logfile import (
    FORMAT_VERSION,
    HOST_COLUMNS,
    SIM_PREFIX,
    Column,
    Columns,
    Gap,
    LogMeta,
    LogWriteError,
    LogWriter,
    now_iso,
    read_log,
    robot_time_s,
    row_from,
    telemetry_columns,
)

__all__ = [
    "FORMAT_VERSION",
    "HOST_COLUMNS",
    "SIM_PREFIX",
    "Column",
    "Columns",
    "Gap",
    "LogMeta",
    "LogWriteError",
    "LogWriter",
    "now_iso",
    "read_log",
    "robot_time_s",
    "row_from",
    "telemetry_columns",
]
