"""A client written from docs/protocol.md alone talks to the simulator over a real pty.

No fuzzydrive import on the client side: pyserial, binascii.crc_hqx, struct, its own COBS, and
the message ids, payload sizes, seed rule and example frames as the page states them.
"""

from __future__ import annotations

import binascii
import contextlib
import re
import struct
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import serial

DOC = (Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text(encoding="utf-8")
FROZEN_SEED = 0xFFFF  # "use the fixed seed **0xFFFF**"
FROZEN_IDS = (0x01, 0x02)


def doc_messages() -> dict[str, tuple[int, int]]:
    """name -> (id, payload bytes) from the page's Messages table."""
    rows = re.findall(r"^\| 0x([0-9A-F]{2}) \| `(\w+)`[^|]*\| \w+ \| (\d+) \| (\d+) \|", DOC, re.M)
    return {name: (int(i, 16), int(n)) for i, name, n, _ in rows}


MSG = doc_messages()


def cobs_encode(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block.clear()
        else:
            block.append(b)
    return bytes(out + bytes([len(block) + 1]) + block)  # frames are < 254 bytes


def cobs_decode(data: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1 : i + code]
        i += code
        if i < len(data):
            out.append(0)
    return bytes(out)


def seed_from_hash(h: int) -> int:
    fp = (h >> 16) ^ (h & 0xFFFF)
    return 0xFFFE if fp == 0xFFFF else fp


def test_the_pages_example_frames_are_consistent() -> None:
    examples = re.findall(
        r"(HELLO_REQUEST|STATUS_REQUEST|TWIST)[^`]*?with seq (\d+)(?: and seed 0x([0-9A-F]{4})|, "
        r"valid for every version): `([0-9a-f ]+)`",
        DOC,
    )
    assert len(examples) == 3
    for name, seq, seed, wire_hex in examples:
        wire = bytes.fromhex(wire_hex)
        assert wire[-1] == 0 and 0 not in wire[:-1]
        frame = cobs_decode(wire[:-1])
        body, crc = frame[:-2], struct.unpack("<H", frame[-2:])[0]
        assert body[0] == MSG[name][0] and body[1] == int(seq)
        assert len(body) - 2 == MSG[name][1]
        assert binascii.crc_hqx(body, int(seed, 16) if seed else FROZEN_SEED) == crc
        assert cobs_encode(frame) + b"\x00" == wire
    assert seed_from_hash(0xAC2046CC) == 0xEAEC  # the page's worked example


class DocClient:
    def __init__(self, path: str) -> None:
        self.port = serial.Serial(path, 115200, timeout=0.02, exclusive=True)
        self.seed: int | None = None
        self.seq = 0
        self.buf = bytearray()
        self.bad_crc = 0

    def close(self) -> None:
        self.port.close()

    def send(self, name: str, payload: bytes = b"") -> int:
        mid, size = MSG[name]
        assert len(payload) == size
        seq, self.seq = self.seq, (self.seq + 1) & 0xFF
        body = bytes([mid, seq]) + payload
        assert self.seed is not None or mid in FROZEN_IDS
        seed = FROZEN_SEED if mid in FROZEN_IDS else int(self.seed or 0)
        self.port.write(cobs_encode(body + struct.pack("<H", binascii.crc_hqx(body, seed))) + b"\0")
        return seq

    def frames(self, timeout: float) -> Iterator[tuple[int, bytes]]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.buf += self.port.read(4096)
            while 0 in self.buf:
                i = self.buf.index(0)
                raw, self.buf[: i + 1] = bytes(self.buf[:i]), b""
                if not raw:
                    continue
                f = cobs_decode(raw)
                mid = f[0]
                if mid not in FROZEN_IDS and self.seed is None:
                    continue  # no seed yet: not readable
                seed = FROZEN_SEED if mid in FROZEN_IDS else int(self.seed or 0)
                if binascii.crc_hqx(f[:-2], seed) != struct.unpack("<H", f[-2:])[0]:
                    self.bad_crc += 1
                    continue
                yield mid, f[2:-2]

    def wait(
        self, name: str, timeout: float = 2.0, pred: Callable[[bytes], bool] | None = None
    ) -> bytes:
        mid, size = MSG[name]
        for got, payload in self.frames(timeout):
            if got == mid and (pred is None or pred(payload)):
                assert len(payload) == size
                return payload
        raise AssertionError(f"no {name} within {timeout} s")

    def acked(self, name: str, seq: int) -> bytes:
        mid = MSG[name][0]
        return self.wait("ACK", pred=lambda p: p[0] == mid and p[1] == seq)


@pytest.fixture
def sim_pty(tmp_path: Path) -> Iterator[str]:
    pytest.importorskip("fuzzydrive_sim.server", reason="simulator (fuzzydrive_sim) absent")
    from tests.sim.helpers import pty_server

    with pty_server("--speed", "4", "--seed", "2") as (_, port):
        yield port


@pytest.mark.slow
def test_a_client_from_the_page_drives_the_simulator(sim_pty: str) -> None:
    with contextlib.closing(DocClient(sim_pty)) as c:
        c.send("HELLO_REQUEST")
        hello = struct.unpack("<BBBHIIHBBB", c.wait("HELLO"))
        assert hello[6] == 50 and hello[8] & 0x02  # loop rate, HelloFlags.simulator
        c.seed = seed_from_hash(hello[4])

        status = _status(c)
        assert status[10] == 0  # disarmed
        c.send("PARAM_GET", bytes([1]))  # kp_base
        pid, value, lo, hi, default = struct.unpack("<Biiii", c.wait("PARAM_VALUE"))
        assert (pid, lo, hi) == (1, 0, 30000) and value == default
        seq = c.send("PARAM_SET", struct.pack("<Bi", 1, 2500))
        c.acked("PARAM_SET", seq)
        assert struct.unpack("<Biiii", c.wait("PARAM_VALUE"))[:2] == (1, 2500)
        seq = c.send("PARAM_SET", struct.pack("<Bi", 1, hi + 1))
        nack = c.wait("NACK", pred=lambda p: p[0] == MSG["PARAM_SET"][0] and p[1] == seq)
        assert nack[2] == 4  # out_of_range, never clamped

        c.acked("ARM", c.send("ARM"))
        x0 = None
        for _ in range(40):  # 0.2 m/s straight ahead for about 2 s of simulated time
            c.acked("TWIST", c.send("TWIST", struct.pack("<hh", 200, 0)))
            tel = c.wait("TELEMETRY")
            _t, state, traj_state, x_mm = struct.unpack_from("<IBBh", tel)
            x0 = x_mm if x0 is None else x0
        assert (state, traj_state) == (1, 1)  # armed, running
        _controller, _inner, kind, fault = struct.unpack_from("<BBBB", c.wait("TELEMETRY_DIAG"))
        assert (kind, fault) == (4, 0)  # twist, no fault
        assert x_mm - x0 > 100
        c.acked("DISARM", c.send("DISARM"))
        assert _status(c)[10] == 0 and c.bad_crc == 0


def _status(c: DocClient) -> tuple[int, ...]:
    c.send("STATUS_REQUEST")
    return struct.unpack("<IIHHHHHHHHBBBBB", c.wait("STATUS"))
