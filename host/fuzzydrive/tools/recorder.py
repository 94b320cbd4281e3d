"""Former home of `fuzzydrive.session.recorder` (kept so that older imports work)."""

from fuzzydrive.session.recorder import (
    NO_TRUTH_AFTER,
    RESTART_WINDOW_MS,
    Recorder,
    hello_text,
    is_simulator,
    print_summary,
    record,
)

__all__ = [
    "NO_TRUTH_AFTER",
    "RESTART_WINDOW_MS",
    "Recorder",
    "hello_text",
    "is_simulator",
    "print_summary",
    "record",
]
