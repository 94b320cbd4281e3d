"""Registration of the ``sim://`` and ``simavr://`` pyserial URL schemes (handlers:
``fuzzydrive_sim.protocol_sim`` and ``fuzzydrive_sim.protocol_simavr``)."""

from __future__ import annotations

import serial

PACKAGE = "fuzzydrive_sim"


def register() -> None:
    """Make ``serial.serial_for_url("sim://...")`` open an in-process simulated robot (and
    ``simavr://...`` one whose controller is the firmware ELF in simavr).

    Idempotent. pyserial imports ``<package>.protocol_<scheme>`` for each package listed in
    ``serial.protocol_handler_packages``.
    """
    if PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(PACKAGE)
