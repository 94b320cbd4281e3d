"""Former home of `fuzzydrive.cliutil` (kept so that older imports work)."""

from fuzzydrive.cliutil import (
    PORT_HELP,
    add_json,
    add_port,
    bits_names,
    cannot_write,
    connected,
    enum_name,
    finite,
    formatter,
    int_at_least,
    non_negative,
    positive,
    positive_int,
    print_json,
)

__all__ = [
    "PORT_HELP",
    "add_json",
    "add_port",
    "bits_names",
    "cannot_write",
    "connected",
    "enum_name",
    "finite",
    "formatter",
    "int_at_least",
    "non_negative",
    "positive",
    "positive_int",
    "print_json",
]
