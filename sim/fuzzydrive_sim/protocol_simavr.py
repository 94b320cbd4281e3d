"""pyserial URL handler ``simavr://``: the firmware ELF in simavr around the simulator's plant.

``serial.serial_for_url("simavr://?elf=build/firmware/firmware.elf&seed=3&speed=max")`` after
:func:`fuzzydrive_sim.urls.register`. The parameters of ``sim://`` (``seed``, ``speed``,
``disturbance``, ``robot``, ``set``, ``truth``; same meaning, same defaults) plus

``elf``         the firmware ELF (default ``build/firmware/firmware.elf``; ``make firmware-elf``)

The port behaves as a ``sim://`` port (virtual time at ``speed=max``, a paced background thread
otherwise); the robot is a `fuzzydrive_sim.pil.PilRobot`: the same plant and seed, the real AVR
firmware as the controller. For the same options its TELEMETRY is the SIL's but for the
execution times (docs/simulator.md, "Processor in the loop").
"""

from __future__ import annotations

import urllib.parse
from typing import Any

from serial.serialutil import SerialException

from fuzzydrive_sim import protocol_sim
from fuzzydrive_sim.pil import DEFAULT_ELF, build_pil_robot
from fuzzydrive_sim.robot import Robot
from fuzzydrive_sim.simavr import SimAVRError

#: Valid URL parameters.
URL_PARAMS = ("elf", *protocol_sim.URL_PARAMS)


def parse_simavr_url(url: str) -> dict[str, Any]:
    """Options of a ``simavr://`` URL (``sim://``'s plus ``elf``).

    Raises
    ------
    ValueError
        Wrong scheme, unknown or repeated parameter, malformed value.
    """
    parts = urllib.parse.urlsplit(url)
    if parts.scheme.lower() != "simavr":
        raise ValueError(f"expected a simavr:// URL, got {url!r}")
    if parts.netloc or parts.path not in ("", "/"):
        raise ValueError(f"simavr:// URL takes only ?parameters ({', '.join(URL_PARAMS)}): {url!r}")
    query = urllib.parse.parse_qsl(parts.query, keep_blank_values=True)
    elf = [v for k, v in query if k == "elf"]
    if len(elf) > 1:
        raise ValueError(f"simavr:// URL: parameter 'elf' given {len(elf)} times")
    rest = urllib.parse.urlencode([(k, v) for k, v in query if k != "elf"])
    try:
        opts = protocol_sim.parse_sim_url("sim://?" + rest)
    except ValueError as exc:
        msg = str(exc).replace("sim://", "simavr://")
        if "unknown parameter" in msg:
            msg = msg.split("; valid:")[0] + f"; valid: {', '.join(URL_PARAMS)}"
        raise ValueError(msg) from None
    opts["elf"] = elf[0] if elf else DEFAULT_ELF
    return opts


class Serial(protocol_sim.Serial):
    """The PIL robot as a pyserial port (see the module docstring and `protocol_sim.Serial`)."""

    def from_url(self, url: str) -> dict[str, Any]:
        """Parse and check a ``simavr://`` URL (pyserial convention)."""
        return parse_simavr_url(url)

    def _build(self, opts: dict[str, Any], overrides: list[str]) -> Robot:
        try:
            return build_pil_robot(
                elf=opts["elf"],
                robot=opts["robot"],
                disturbance=opts["disturbance"],
                seed=opts["seed"],
                overrides=overrides,
                pose_feedback=opts["pose"],
            )
        except SimAVRError as exc:  # no ELF, no harness library, not this firmware
            raise SerialException(str(exc)) from None

    def close(self) -> None:
        """Stop the robot and free the simulated MCU."""
        robot = self.robot
        super().close()
        close = getattr(robot, "close", None)
        if close is not None:
            close()
