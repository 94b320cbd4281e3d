"""Telemetry log files (CSV): the columns, a writer that flushes every row, and `read_log`.

Format (docs/host-tools.md): line 1 is the header row (column names; each carries its unit as a
suffix where it has one), then ``# key: value`` metadata lines (``# units: ...`` gives every
column's unit in order), then one row per TELEMETRY frame. A reconnection is a ``# gap: ...``
comment row and a new ``segment`` number; frames lost on the link show in ``lost_frames``. The
file ends with a ``# end: {json}`` line with the counters (absent when the logger was killed).
Readable by ``numpy.genfromtxt(path, delimiter=",", names=True, comments="#")`` and by
``pandas.read_csv(path, comment="#")``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from fuzzydrive.protocol import SCHEMA, Message, Schema

FORMAT_VERSION = 1
#: Host columns before the telemetry fields: (name, unit, description).
HOST_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("host_time_s", "s", "host receive time since the log started"),
    ("segment", "", "0, then +1 after each reconnect or robot restart (see # gap rows)"),
    ("lost_frames", "count", "robot frames missing (sequence gap) just before this row"),
)
#: Prefix of the columns of each simulator-only message.
SIM_PREFIX = {"SIM_GROUND_TRUTH": "gt_"}


def _unit(unit: str) -> str:
    return "" if unit.startswith(("bits:", "enum:")) or unit == "param" else unit


@dataclass(frozen=True)
class Column:
    """One CSV column: name, unit, where it comes from (message name or ``"host"``)."""

    name: str
    unit: str
    source: str
    field: str
    description: str


def telemetry_columns(schema: Schema = SCHEMA, ground_truth: bool = True) -> list[Column]:
    """The log's columns from the definition: host columns, TELEMETRY, TELEMETRY_DIAG (its latest
    values carried forward to each row), then sim-only messages."""
    cols = [Column(n, u, "host", n, d) for n, u, d in HOST_COLUMNS]
    for name in ("TELEMETRY", "TELEMETRY_DIAG"):
        m = schema.message(name)
        cols += [Column(f.name, _unit(f.unit), name, f.name, f.description) for f in m.fields]
    if ground_truth:
        for m in schema.messages:
            if getattr(m, "sim_only", False) and m.direction == "to_host":
                prefix = SIM_PREFIX.get(m.name, m.name.lower() + "_")
                cols += [
                    Column(prefix + f.name, _unit(f.unit), m.name, f.name, f.description)
                    for f in m.fields
                ]
    return cols


class LogWriteError(OSError):
    """The log file could not be written (disk full, file size limit, medium removed).

    What was flushed before stays in the file; a partly written row is cut off cleanly by
    `read_log`. The writer is closed and writes nothing more.
    """


@dataclass
class LogWriter:
    """Writes rows as they come (flushed per row), gap rows, and the end line.

    A failed write raises `LogWriteError` once, closes the file, and makes every later call a
    no-op, so a caller's cleanup (`close`, a last held row) cannot raise again.

    Parameters
    ----------
    path : Path
        Output CSV.
    columns : list[Column]
        From `telemetry_columns`.
    meta : dict[str, str]
        Written as ``# key: value`` lines after the header.
    """

    path: Path
    columns: list[Column]
    meta: dict[str, str] = field(default_factory=dict)
    rows: int = 0
    _f: IO[str] | None = None

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = self.path.open("w", encoding="utf-8", newline="\n")
        head = [
            ",".join(c.name for c in self.columns),
            f"# fuzzydrive-log: {FORMAT_VERSION}",
            "# units: " + ",".join(c.unit for c in self.columns),
        ]
        head += [f"# {line}" for k, v in self.meta.items() for line in f"{k}: {v}".splitlines()]
        self._put("\n".join(head) + "\n")

    def _put(self, text: str) -> bool:
        """Write and flush ``text``; False once the writer has failed (nothing written)."""
        if self._f is None:
            return False
        try:
            self._f.write(text)
            self._f.flush()
        except OSError as exc:
            f, self._f = self._f, None
            with contextlib.suppress(OSError):  # the buffered rest cannot be written either
                f.close()
            raise LogWriteError(exc.errno, exc.strerror or str(exc), str(self.path)) from exc
        return True

    def comment(self, text: str) -> None:
        self._put("".join(f"# {line}\n" for line in text.splitlines() or [""]))

    def row(self, values: dict[str, float | int | None]) -> None:
        """One data row; missing values are written as empty cells."""
        cells = []
        for c in self.columns:
            v = values.get(c.name)
            if v is None:
                cells.append("")
            elif isinstance(v, float):
                cells.append(f"{v:.6f}")
            else:
                cells.append(str(int(v)))
        if self._put(",".join(cells) + "\n"):
            self.rows += 1

    def gap(self, start_s: float, end_s: float | None, reason: str) -> None:
        """A ``# gap:`` row: the port was lost from ``start_s`` to ``end_s`` (host time)."""
        end = "never" if end_s is None else f"{end_s:.3f}"
        dur = "" if end_s is None else f" duration_s={end_s - start_s:.3f}"
        self.comment(f"gap: start_s={start_s:.3f} end_s={end}{dur} reason={reason}")

    def close(self, summary: dict[str, Any] | None = None) -> None:
        if self._f is None:
            return
        if summary is not None:
            self._put("# end: " + json.dumps(summary, sort_keys=True) + "\n")
        if self._f is not None:
            self._f.close()
            self._f = None


def row_from(
    t_host_s: float, segment: int, lost: int, tel: Message, sims: dict[str, Message] | None = None
) -> dict[str, float | int | None]:
    """A row's values from a TELEMETRY message and the matching sim-only messages."""
    row: dict[str, float | int | None] = {
        "host_time_s": t_host_s,
        "segment": segment,
        "lost_frames": lost,
    }
    row.update({k: int(v) for k, v in tel.fields.items()})
    for name, m in (sims or {}).items():
        prefix = SIM_PREFIX.get(name, name.lower() + "_")
        row.update({prefix + k: int(v) for k, v in m.fields.items()})
    return row


def now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


@dataclass
class Gap:
    """A ``# gap`` row: host times [s] (``end_s`` None if the port never came back)."""

    start_s: float
    end_s: float | None
    reason: str


@dataclass
class LogMeta:
    """Everything in a log but the data rows.

    Attributes
    ----------
    columns : list[str]
        Column names in file order.
    units : dict[str, str]
        Unit of each column ("" for counts of enumerations and bit sets).
    header : dict[str, str]
        The ``# key: value`` lines (first occurrence of each key).
    gaps : list[Gap]
        Port outages.
    end : dict or None
        The counters of the ``# end`` line (None: the logger did not finish, e.g. killed).
    comments : list[str]
        Every comment line, in order, without ``# ``.
    """

    columns: list[str]
    units: dict[str, str]
    header: dict[str, str]
    gaps: list[Gap]
    end: dict[str, Any] | None
    comments: list[str]

    @property
    def has_ground_truth(self) -> bool:
        return "gt_x_um" in self.columns


Columns = dict[str, npt.NDArray[np.float64]]


def _parse_gap(text: str) -> Gap:
    kv = dict(p.split("=", 1) for p in text.split() if "=" in p)
    end = kv.get("end_s", "never")
    reason = text.split("reason=", 1)[1] if "reason=" in text else ""
    return Gap(float(kv.get("start_s", "nan")), None if end == "never" else float(end), reason)


def read_log(path: str | Path) -> tuple[Columns, LogMeta]:
    """Read a log written by `fuzzydrive log` / `fuzzydrive run`.

    Parameters
    ----------
    path : str or Path
        CSV file.

    Returns
    -------
    columns : dict[str, ndarray]
        Every column as float64 (empty cells, e.g. ground truth missing on a row, are NaN),
        in the file's units (``x_mm`` [mm], ``gt_x_um`` [µm], ``kp_milli`` [1/1000] ...).
        A partly written last line (logger killed mid-write) is dropped.
    meta : LogMeta
        Header lines, units, gaps, end counters.

    Raises
    ------
    ValueError
        Not a fuzzydrive log (no header row).
    """
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    if not lines or lines[0].startswith("#"):
        raise ValueError(f"{path}: not a fuzzydrive log (first line must be the header row)")
    names = lines[0].split(",")
    comments: list[str] = []
    header: dict[str, str] = {}
    gaps: list[Gap] = []
    end: dict[str, Any] | None = None
    units: dict[str, str] = dict.fromkeys(names, "")
    data: list[list[float]] = []
    for line in lines[1:]:
        if line.startswith("#"):
            text = line[1:].strip()
            comments.append(text)
            key, _, value = text.partition(":")
            value = value.strip()
            if key == "units":
                units = dict(zip(names, value.split(","), strict=False))
            elif key == "gap":
                gaps.append(_parse_gap(value))
            elif key == "end":
                try:
                    end = json.loads(value)
                except json.JSONDecodeError:
                    end = None
            elif key and key not in header:
                header[key] = value
            continue
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(names):
            continue  # a torn last line
        try:
            data.append([float(c) if c else math.nan for c in cells])
        except ValueError:
            continue
    arr = np.array(data, dtype=np.float64).reshape(len(data), len(names))
    cols = {n: arr[:, i].copy() for i, n in enumerate(names)}
    return cols, LogMeta(names, units, header, gaps, end, comments)


def robot_time_s(cols: Columns) -> npt.NDArray[np.float64]:
    """A continuous time axis [s]: robot ``t_ms`` per segment, joined on host time at gaps."""
    t = cols["t_ms"] / 1000.0
    seg = cols.get("segment", np.zeros_like(t))
    host = cols.get("host_time_s", t)
    out = np.empty_like(t)
    offset = 0.0
    start = 0
    n = len(t)
    for i in range(1, n + 1):
        if i == n or seg[i] != seg[start]:
            out[start:i] = t[start:i] - t[start] + offset
            if i < n:
                # continue from the end of this segment plus the host-measured outage
                offset = out[i - 1] + max(0.0, float(host[i] - host[i - 1]))
            start = i
    return out
