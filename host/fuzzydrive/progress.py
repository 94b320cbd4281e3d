"""Progress with an ETA on stderr for the long commands (experiment, tune), through tqdm.

On a terminal the bar is redrawn in place; in a log file (CI, ``2> run.log``) a line every
`LOG_INTERVAL_S`, so a long job says how far it is without flooding the file. None: quiet.
"""

from __future__ import annotations

from typing import Never, TextIO

from tqdm import tqdm

__all__ = ["LOG_INTERVAL_S", "progress_bar"]

#: Seconds between two progress lines when stderr is not a terminal.
LOG_INTERVAL_S = 10.0


def progress_bar(total: int, desc: str, out: TextIO | None, unit: str = "run") -> tqdm[Never]:
    """A tqdm bar of ``total`` steps on ``out`` (disabled when ``out`` is None)."""
    tty = out is not None and out.isatty()
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=out,
        disable=out is None,
        mininterval=0.2 if tty else LOG_INTERVAL_S,
        maxinterval=LOG_INTERVAL_S,
        dynamic_ncols=tty,
        ascii=not tty,
        leave=True,
    )
