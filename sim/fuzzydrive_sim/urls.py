"""Registration of the ``sim://`` pyserial URL scheme (handler: fuzzydrive_sim.protocol_sim)."""

from __future__ import annotations

import serial

PACKAGE = "fuzzydrive_sim"


def register() -> None:
    """Make ``serial.serial_for_url("sim://...")`` open an in-process simulated robot.

    Idempotent. pyserial imports ``<package>.protocol_<scheme>`` for each package listed in
    ``serial.protocol_handler_packages``.
    """
    if PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(PACKAGE)
