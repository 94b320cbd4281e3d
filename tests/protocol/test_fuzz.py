"""Fuzzing the C++ receive path: random bytes and mutated frames, differential against Python."""

from __future__ import annotations

import random

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzydrive.protocol import DEFAULT, Codec

from .helpers import ProtoLib, random_fields

LINK_COUNTERS = ("rx_frames", "crc_errors", "framing_errors", "overruns")


def _python_counts(codec: Codec, data: bytes) -> dict[str, int]:
    dec = codec.decoder()
    msgs = dec.feed(data)
    c = dec.counters
    return {
        "rx_frames": c.rx_frames,
        "crc_errors": c.crc_errors,
        "framing_errors": c.framing_errors,
        "overruns": c.overruns,
        "typed": len(msgs) + c.unknown_messages + c.length_errors,
    }


def _cpp_counts(lib: ProtoLib, data: bytes) -> dict[str, int]:
    c = lib.fuzz_feed(data)
    out = {k: c[k] for k in LINK_COUNTERS}
    out["typed"] = c["typed_ok"] + c["typed_bad"] + c["unknown_id"]
    return out


def _valid_frames(codec: Codec, rng: random.Random, n: int) -> list[bytes]:
    msgs = codec.schema.firmware_messages()
    return [
        codec.encode_frame(m.name, rng.randrange(256), **random_fields(codec, m, rng))
        for m in (rng.choice(msgs) for _ in range(n))
    ]


def _mutate(frame: bytes, rng: random.Random) -> bytes:
    """A damaged copy of ``frame`` (always different from it)."""
    while True:
        m = _mutate_once(frame, rng)
        if m != frame:
            return m


def _mutate_once(frame: bytes, rng: random.Random) -> bytes:
    b = bytearray(frame)
    kind = rng.randrange(4)
    if kind == 0:  # 1-3 bit flips
        for _ in range(rng.randint(1, 3)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    elif kind == 1:  # a byte replaced
        b[rng.randrange(len(b))] = rng.randrange(256)
    elif kind == 2:  # truncation (the delimiter kept)
        del b[rng.randrange(len(b) - 1) : -1]
    else:  # a byte inserted
        b.insert(rng.randrange(len(b)), rng.randrange(1, 256))
    return bytes(b)


@given(st.binary(max_size=500))
@settings(max_examples=400, deadline=None)
def test_cpp_and_python_agree_on_any_bytes(lib: ProtoLib, data: bytes) -> None:
    assert _cpp_counts(lib, data) == _python_counts(DEFAULT, data)


def test_random_bytes_bulk(lib: ProtoLib, codec: Codec) -> None:
    """210,000 random inputs (1-120 bytes, zero-heavy and zero-free), each after a delimiter."""
    rng = np.random.default_rng(5)
    total_inputs = 0
    for zero_p in (0.0, 0.02, 0.3):
        n = 70_000
        lengths = rng.integers(1, 121, size=n)
        data = rng.integers(1, 256, size=int(lengths.sum()), dtype=np.uint8)
        zeros = rng.random(data.size) < zero_p
        data[zeros] = 0
        # One delimiter before each input, so each one is a fresh frame attempt.
        idx = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        stream = np.insert(data, idx, 0).tobytes() + b"\x00"
        c = lib.fuzz_feed(stream)
        total_inputs += n
        # Accepted frames out of random bytes only by CRC chance (about 1 in 65536 candidates).
        assert c["rx_frames"] <= 20, c
        if zero_p == 0.0:
            # No zeros inside: exactly one frame attempt per input.
            attempts = sum(c[k] for k in LINK_COUNTERS)
            assert attempts == n
        # Differential check on a slice (Python is slower).
        part = stream[:60_000]
        assert _cpp_counts(lib, part) == _python_counts(codec, part)
    assert total_inputs >= 200_000


def test_mutated_frames_bulk(lib: ProtoLib, codec: Codec) -> None:
    """150,000 mutated valid frames: nothing crashes; accepted only by CRC chance, counted."""
    rng = random.Random(6)
    frames = _valid_frames(codec, rng, 2000)
    n = 150_000
    mutated = [_mutate(rng.choice(frames), rng) for _ in range(n)]
    stream = b"".join(b"\x00" + m for m in mutated)
    c = lib.fuzz_feed(stream)
    # Every mutation changes the bytes between two delimiters, so every accepted frame is a
    # damaged frame whose CRC matched by chance: expect about n/65536 of them, allow 4x.
    chance = n / 65536
    assert c["rx_frames"] <= 4 * chance + 4, c
    print(f"\n{n} mutated frames: {c}; CRC-chance bound {chance:.1f}")
    part = b"".join(b"\x00" + m for m in mutated[:3000])
    assert _cpp_counts(lib, part) == _python_counts(codec, part)


def test_valid_frames_survive_garbage_around_them(lib: ProtoLib, codec: Codec) -> None:
    rng = random.Random(7)
    frames = _valid_frames(codec, rng, 3000)
    noise = [bytes(rng.randrange(256) for _ in range(rng.randrange(40))) for _ in frames]
    # Garbage, then a delimiter, then a valid frame: the frame must always be received.
    stream = b"".join(g + b"\x00" + f for g, f in zip(noise, frames, strict=True))
    c = lib.fuzz_feed(stream)
    assert c["typed_ok"] >= len(frames)
    assert c["typed_ok"] <= len(frames) + 2  # + CRC-chance frames from the garbage
