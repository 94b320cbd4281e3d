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
import shutil
import subprocess
from pathlib import Path

import pytest

from fuzzydrive_sim.simavr import SimAVR

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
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
    if shutil.which("avr-g++") is None:
        pytest.skip("avr-g++ not installed")
    out = tmp_path_factory.mktemp("link") / "link.elf"
    cmd = [
        "avr-g++", "-mmcu=atmega328p", "-DF_CPU=16000000L", "-Os", "-std=gnu++14",
        "-fno-exceptions", "-fno-threadsafe-statics", "-Wall", "-Wextra", "-Werror",
        "-mcall-prologues", "-mrelax",
        f"-I{ROOT / 'firmware/core'}", f"-I{ROOT / 'firmware/generated'}",
        f"-I{ROOT / 'firmware/hal/avr'}",
        str(HERE / "link_selftest.cpp"), str(ROOT / "firmware/core/link.cpp"), "-o", str(out),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def _symbols(elf: Path) -> dict[str, int]:
    nm = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    syms = {}
    for line in nm.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2].startswith("fd_t_"):
            syms[parts[2]] = int(parts[0], 16) & 0xFFFF  # data space: drop the 0x800000 tag
    return syms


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
    syms = _symbols(link_elf)
    sim = SimAVR(link_elf, lib=harness_lib)
    rng = random.Random(12)
    try:
        sim.run(50000)  # past the start-up code (.bss clearing)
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
        for cap, start, payload in cases:
            msg_id = rng.choice((0x42, 0x40, 0x01))
            seq = rng.choice((0, 1, 255, rng.randrange(256)))
            for k, v in enumerate(payload):
                sim.write(syms["fd_t_payload"] + k, v)
            for name, v in (("len", len(payload)), ("msg_id", msg_id), ("seq", seq),
                            ("cap", cap), ("start", start)):  # fmt: skip
                sim.write(syms[f"fd_t_{name}"], v)
            sim.write(syms["fd_t_cmd"], 1)
            for _ in range(100):
                sim.run(5000)
                if sim.read(syms["fd_t_cmd"]) == 0:
                    break
            else:
                pytest.fail("the AVR test program did not finish a frame")
            n = sim.read(syms["fd_t_out_len"])
            got = bytes(sim.read(syms["fd_t_out"] + k) for k in range(n))
            want = _frame(msg_id, seq, payload)
            if got != want:
                bad.append((cap, start, msg_id, seq, payload.hex(), got.hex(), want.hex()))
        assert not bad, (len(bad), bad[:3])
    finally:
        sim.close()
