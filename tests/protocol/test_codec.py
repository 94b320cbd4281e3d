"""Python codec: COBS, CRC, every message, streaming decoder, schema mismatch, budget."""

from __future__ import annotations

import binascii
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzydrive.protocol import (
    DEFAULT,
    CobsError,
    Codec,
    Message,
    cobs_decode,
    cobs_encode,
    crc16,
    hello_mismatch,
)
from fuzzydrive.protocol.docgen import telemetry_budget
from fuzzydrive.protocol.schema import FROZEN_CRC_SEED

from .helpers import other_codec, random_fields


@pytest.mark.parametrize(
    ("data", "encoded"),
    [
        (b"", b"\x01"),
        (b"\x00", b"\x01\x01"),
        (b"\x00\x00", b"\x01\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    ],
)
def test_cobs_known_vectors(data: bytes, encoded: bytes) -> None:
    assert cobs_encode(data) == encoded
    assert cobs_decode(encoded) == data


@pytest.mark.parametrize("n", [253, 254, 255, 508, 509])
def test_cobs_long_runs(n: int) -> None:
    data = bytes((i % 255) + 1 for i in range(n))
    enc = cobs_encode(data)
    assert 0 not in enc
    assert enc[0] == (0xFF if n >= 254 else n + 1)
    assert len(enc) == n + 1 + n // 254
    assert cobs_decode(enc) == data
    with_zero = data + b"\x00" + data
    assert cobs_decode(cobs_encode(with_zero)) == with_zero


@pytest.mark.parametrize("bad", [b"", b"\x00", b"\x03\x11", b"\x02\x00", b"\x05\x01\x02"])
def test_cobs_rejects_malformed(bad: bytes) -> None:
    with pytest.raises(CobsError):
        cobs_decode(bad)


@given(st.binary(max_size=600))
def test_cobs_roundtrip_property(data: bytes) -> None:
    enc = cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + 1 + len(data) // 254
    assert cobs_decode(enc) == data


def test_crc_known_vectors() -> None:
    # CRC-16/CCITT-FALSE (init 0xFFFF) and XMODEM (init 0) check values of "123456789".
    assert crc16(b"123456789", 0xFFFF) == 0x29B1
    assert crc16(b"123456789", 0x0000) == 0x31C3
    assert crc16(b"", 0x1234) == 0x1234


def test_every_message_roundtrips(codec: Codec) -> None:
    rng = random.Random(1)
    for mdef in codec.schema.messages:
        for _ in range(20):
            fields = random_fields(codec, mdef, rng)
            seq = rng.randrange(256)
            wire = codec.encode_frame(mdef.name, seq, **fields)
            assert wire.endswith(b"\x00") and 0 not in wire[:-1]
            assert len(wire) == codec.wire_size(mdef.name)
            (msg,) = codec.decode_frames(wire)
            assert (msg.name, msg.msg_id, msg.seq, msg.fields) == (mdef.name, mdef.id, seq, fields)
            assert codec.encode(msg) == wire


def test_enum_fields_decode_to_int_enums(codec: Codec) -> None:
    wire = codec.encode_frame("NACK", 7, msg_id=0x11, seq=3, code=5)
    (msg,) = codec.decode_frames(wire)
    code = msg["code"]
    assert code == codec.enums["NackCode"].BAD_STATE
    assert isinstance(code, codec.enums["NackCode"])


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"v_mm_s": 2001, "omega_mrad_s": 0}, r"TWIST\.v_mm_s = 2001 outside \[-2000, 2000\]"),
        ({"v_mm_s": 0, "omega_mrad_s": -40000}, r"omega_mrad_s"),
        ({"v_mm_s": 0}, "missing"),
        ({"v_mm_s": 0, "omega_mrad_s": 0, "x": 1}, "unknown"),
    ],
)
def test_encode_refuses_bad_values(codec: Codec, fields: dict[str, int], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        codec.encode_frame("TWIST", 0, **fields)


def test_encode_refuses_type_range_and_enum(codec: Codec) -> None:
    with pytest.raises(ValueError, match=r"PARAM_GET\.id = 256 outside \[0, 255\]"):
        codec.encode_frame("PARAM_GET", 0, id=256)
    with pytest.raises(ValueError, match="not a ControllerMode"):
        codec.encode_frame("SET_MODE", 0, controller=7, inner=0)


def test_decoder_counts_errors_and_resyncs(codec: Codec) -> None:
    good = codec.encode_frame("ARM", 1)
    bad_crc = bytearray(codec.encode_frame("PARAM_GET", 2, id=5))
    bad_crc[2] ^= 0x40
    dec = codec.decoder()
    stream = (
        b"\x00\x00"  # idle
        + b"\x05\x11\x22"  # truncated block
        + b"\x00"
        + b"\x02\x11\x00"  # 1 byte frame
        + bytes(bad_crc)
        + bytes(range(1, 200)) * 2  # oversize
        + b"\x00"
        + good
    )
    msgs = dec.feed(stream)
    assert [m.name for m in msgs] == ["ARM"]
    c = dec.counters
    assert (c.rx_frames, c.framing_errors, c.crc_errors, c.overruns) == (1, 2, 1, 1)


def test_decoder_chunking_does_not_matter(codec: Codec) -> None:
    rng = random.Random(2)
    stream = b"".join(
        codec.encode_frame(m.name, i, **random_fields(codec, m, rng))
        for i, m in enumerate(codec.schema.messages)
    )
    whole = codec.decoder().feed(stream)
    dec = codec.decoder()
    parts: list[object] = []
    for b in stream:
        parts += dec.feed(bytes([b]))
    assert parts == whole and len(whole) == len(codec.schema.messages)


def test_unknown_id_and_bad_length_with_valid_crc_are_counted(codec: Codec) -> None:
    dec = codec.decoder()
    assert dec.feed(codec.frame_raw(0x3E, 0, b"")) == []
    assert dec.feed(codec.frame_raw(0x11, 0, b"\x01")) == []  # ARM takes no payload
    assert (dec.counters.unknown_messages, dec.counters.length_errors) == (1, 1)


@given(st.binary(max_size=400))
@settings(max_examples=300)
def test_decoder_is_total_on_garbage(data: bytes) -> None:
    codec = DEFAULT
    dec = codec.decoder()
    got = dec.feed(data)
    for msg in got:  # anything returned is a well-formed message: it survives a round trip
        assert codec.decode_frames(codec.encode(msg)) == [msg]
    c = dec.counters
    # every completed frame (bytes up to a 0x00) is accounted for exactly once
    completed = sum(1 for part in data.split(b"\x00")[:-1] if part)
    assert c.rx_frames == len(got) + c.unknown_messages + c.length_errors
    assert c.rx_frames + c.crc_errors + c.framing_errors + c.overruns == completed


def test_schema_mismatch_frames_are_rejected(codec: Codec) -> None:
    other = other_codec()
    assert other.schema.fingerprint16 != codec.schema.fingerprint16
    wire = other.encode_frame("TWIST", 5, v_mm_s=100, omega_mrad_s=0)
    dec = codec.decoder()
    assert dec.feed(wire) == []
    assert dec.counters.crc_errors == 1
    # ... and the same with an explicitly wrong seed.
    dec2 = codec.decoder(seed=other.schema.fingerprint16)
    assert [m.name for m in dec2.feed(wire)] == ["TWIST"]


def test_hello_is_readable_across_schemas(codec: Codec) -> None:
    other = other_codec()
    fields = {
        "fw_major": 0, "fw_minor": 3, "fw_patch": 1,
        "protocol_version": codec.schema.protocol_version,  # the same version, another schema
        "schema_hash": other.schema.hash32, "gain_table_hash": 0xDEADBEEF, "loop_rate_hz": 50,
        "reset_cause": 3, "flags": 1, "build_flags": 0,
    }  # fmt: skip
    wire = other.encode_frame("HELLO", 0, **fields)
    body = cobs_decode(wire[:-1])
    assert int.from_bytes(body[-2:], "little") == binascii.crc_hqx(body[:-2], FROZEN_CRC_SEED)
    (hello,) = codec.decode_frames(wire)
    assert hello["schema_hash"] != codec.schema.hash32  # so the host can say: update one side
    assert hello.fields == fields
    msg = hello_mismatch(hello, codec.schema)
    assert msg is not None and "same commit" in msg and "firmware 0.3.1" in msg
    assert hello_mismatch(codec.decode_frames(codec.encode(hello))[0], other.schema) is None
    newer = Message(hello.name, hello.msg_id, 0, {**fields, "protocol_version": 99})
    assert "update the host" in (hello_mismatch(newer, codec.schema) or "")
    older = Message(hello.name, hello.msg_id, 0, {**fields, "protocol_version": 0})
    assert "flash" in (hello_mismatch(older, codec.schema) or "")
    # HELLO_REQUEST from this host is readable by the other side too.
    assert [m.name for m in other.decode_frames(codec.encode_frame("HELLO_REQUEST", 9))] == [
        "HELLO_REQUEST"
    ]


def test_telemetry_fits_a_38400_baud_link(codec: Codec) -> None:
    # Both telemetry frames at their default rates (50 Hz and every diag_divider ticks) within
    # 60 % of a Bluetooth serial module's 38,400 baud.
    fast, diag, diag_hz, share = telemetry_budget(codec.schema)
    assert fast == codec.wire_size("TELEMETRY") and diag == codec.wire_size("TELEMETRY_DIAG")
    assert 0 < diag_hz <= 5
    by_hand = (fast * 50 + diag * diag_hz) * 10 / 38400 * 100
    assert abs(share - by_hand) < 1e-9
    assert share <= 60.0, f"{fast} B at 50 Hz + {diag} B at {diag_hz} Hz: {share:.1f} % of 38,400"
    assert codec.schema.max_payload() < 250


def test_docstring_examples() -> None:
    import doctest

    import fuzzydrive.protocol.codec as module

    assert doctest.testmod(module).failed == 0


def test_integer_like_values_are_encoded_and_others_refused(codec: Codec) -> None:
    """numpy integers (a harness computing commands with numpy) encode as the int they are."""
    import numpy as np

    want = codec.encode_frame("TWIST", 3, v_mm_s=200, omega_mrad_s=-100)
    assert codec.encode_frame("TWIST", 3, v_mm_s=np.int16(200), omega_mrad_s=np.int64(-100)) == want
    for bad in (True, 200.0, "200", np.float64(200)):
        with pytest.raises(ValueError, match=r"TWIST\.v_mm_s: expected int"):
            codec.encode_frame("TWIST", 3, v_mm_s=bad, omega_mrad_s=0)
