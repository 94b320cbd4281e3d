"""Host side of the link: open a port by pyserial URL, talk to a robot or the simulator."""

from fuzzydrive.client.connection import (
    RETRY_SAFE,
    CommandRefused,
    CommandTimeout,
    Connection,
    LinkError,
    LinkStats,
    NoHello,
    PortLost,
    Received,
    SchemaMismatch,
)
from fuzzydrive.client.port import (
    BAUD,
    KNOWN_BOARDS,
    Candidate,
    PortError,
    choose_port,
    ensure_sim_scheme,
    find_arduinos,
    is_hardware,
    open_port,
)

Robot = Connection

__all__ = [
    "BAUD",
    "KNOWN_BOARDS",
    "RETRY_SAFE",
    "Candidate",
    "CommandRefused",
    "CommandTimeout",
    "Connection",
    "LinkError",
    "LinkStats",
    "NoHello",
    "PortError",
    "PortLost",
    "Received",
    "Robot",
    "SchemaMismatch",
    "choose_port",
    "ensure_sim_scheme",
    "find_arduinos",
    "is_hardware",
    "open_port",
]
