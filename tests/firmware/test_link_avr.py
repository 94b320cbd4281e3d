"""The link's AVR assembly payload loop (CRC + COBS into the TX ring) gives the reference frame.

firmware/core/link.cpp encodes the payload of Link::send in assembly on the AVR (the host build
runs the C form). This runs the AVR build in simavr on payloads of every length, with zero runs,
no zeros and all zeros, starting at every position of the ring (so the frame wraps at every
offset, including inside a zero run and at the CRC), and checks the wire bytes against the
reference encoder: crc_hqx over msg_id, seq and the payload, COBS, 0x00 delimiter.
"""

from __future__ import annotations

import binascii
import random
import re
from pathlib import Path

import pytest

from .avrprog import ROOT, AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

PROTOCOL_H = (ROOT / "firmware/generated/protocol.h").read_text()


def _constant(name: str) -> int:
    m = re.search(rf"constexpr \w+ {name} = (0x[0-9A-Fa-f]+|\d+)u?;", PROTOCOL_H)
    assert m, name
    return int(m.group(1), 0)


FINGERPRINT = _constant("kSchemaFingerprint16")  # the Link's default seed
FROZEN_SEED = _constant("kFrozenCrcSeed")
FROZEN_IDS = {0x01, 0x02}  # proto::is_frozen: HELLO, HELLO_REQUEST
MAX_PAYLOAD = _constant("kMaxPayload")


@pytest.fixture(scope="module")
def link_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    return build(tmp_path_factory, "link_selftest.cpp", ["link.cpp"], ["-mrelax"])


def _cobs(data: bytes) -> bytes:
    out = bytearray()
    for block in data.split(b"\x00"):
        out.append(len(block) + 1)
        out += block
    return bytes(out)  # < 254 bytes per frame: no 0xFF blocks


def _frame(msg_id: int, seq: int, payload: bytes) -> bytes:
    body = bytes([msg_id, seq]) + payload
    crc = binascii.crc_hqx(body, FROZEN_SEED if msg_id in FROZEN_IDS else FINGERPRINT)
    return _cobs(body + bytes([crc & 0xFF, crc >> 8])) + b"\x00"


def _payloads() -> list[bytes]:
    rng = random.Random(11)
    out = [b"", b"\x00", b"\x01", b"\x00\x00", b"\x00" * MAX_PAYLOAD, b"\xff" * MAX_PAYLOAD]
    for n in range(1, MAX_PAYLOAD + 1):
        out.append(bytes(rng.choice((0, 0, 1, 0xFF, rng.randrange(256))) for _ in range(n)))
        out.append(bytes(rng.randrange(1, 256) for _ in range(n)))
    return out


def test_link_send_on_the_avr_gives_the_reference_frame(link_elf: Path, harness_lib: Path) -> None:
    rng = random.Random(12)
    cases = []
    payloads = _payloads()
    for cap in (75, 128, 200):
        for start in range(cap):
            p = payloads[rng.randrange(len(payloads))]
            cases.append((cap, start, p))
        for p in payloads[:6]:  # the extremes at the wrap-sensitive offsets
            for start in (0, 1, cap - 1, cap - 2, cap - 3, cap - 4, cap - 5):
                cases.append((cap, start, p))
    bad = []
    with AvrProgram(link_elf, harness_lib) as prog:
        for cap, start, payload in cases:
            msg_id = rng.choice((0x42, 0x40, 0x01))
            seq = rng.choice((0, 1, 255, rng.randrange(256)))
            prog.put_bytes("fd_t_payload", payload)
            for name, v in (("len", len(payload)), ("msg_id", msg_id), ("seq", seq),
                            ("cap", cap), ("start", start)):  # fmt: skip
                prog.put(f"fd_t_{name}", v, size=1)
            prog.command(1)
            got = prog.get_bytes("fd_t_out", prog.get("fd_t_out_len", size=1, signed=False))
            want = _frame(msg_id, seq, payload)
            if got != want:
                bad.append((cap, start, msg_id, seq, payload.hex(), got.hex(), want.hex()))
    assert not bad, (len(bad), bad[:3])
