"""Link counters saturate in TELEMETRY_DIAG (u8) and STATUS (u16) instead of wrapping."""

from __future__ import annotations

from fuzzydrive.protocol import DEFAULT

from .helpers import Session


def _bad_crc_frame() -> bytes:
    wire = bytearray(DEFAULT.encode_frame("STATUS_REQUEST", 1))
    # Change a CRC byte (COBS-encoded, not a delimiter) to another non-zero value.
    i = len(wire) - 2
    wire[i] = wire[i] % 255 + 1
    return bytes(wire)


def test_crc_errors_saturate_past_16_bits() -> None:
    s = Session()
    bad = _bad_crc_frame()
    n = 65_536 + 100  # a plain 16-bit conversion would report 100
    s.core.feed(bad * n)
    assert s.read() == []  # damaged frames are not answered
    status = s.send("STATUS_REQUEST")[0]
    assert status["crc_errors"] == 0xFFFF
    s.core.step(0, 0)
    (tlm,) = [m for m in s.read() if m.name == "TELEMETRY_DIAG"]
    assert tlm["crc_errors"] == 255
