"""The C++ framing layer and generated header through the host library (fd_proto_* ABI)."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzydrive.protocol import Codec, crc16

from .helpers import ProtoLib, other_codec, random_fields


def test_constants_match_the_schema(lib: ProtoLib, codec: Codec) -> None:
    info = lib.info()
    s = codec.schema
    assert info.schema_hash32 == s.hash32
    assert info.fingerprint16 == s.fingerprint16
    assert info.protocol_version == s.protocol_version
    assert info.frozen_seed == 0xFFFF
    assert info.max_payload == s.max_payload()
    assert info.max_frame == s.max_payload() + 4
    assert info.max_wire_frame == s.max_payload() + 6
    assert info.param_count == len(s.params)


def test_payload_sizes_match(lib: ProtoLib, codec: Codec) -> None:
    sizes = {m.id: m.size for m in codec.schema.firmware_messages()}
    for msg_id in range(256):
        assert lib.payload_size(msg_id) == sizes.get(msg_id, -1), hex(msg_id)


def test_param_table_matches(lib: ProtoLib, codec: Codec) -> None:
    type_code = {"u8": 0, "i16": 1, "u16": 2, "i32": 3}
    for i, p in enumerate(codec.schema.params):
        rc, row = lib.param_info(i)
        assert rc == 0
        code = 4 if p.enum else type_code[p.type]
        assert row == [p.id, code, p.min, p.max, p.default], p.name
    assert lib.param_info(len(codec.schema.params))[0] == -1


@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
@settings(max_examples=300)
def test_crc_matches_crc_hqx(lib: ProtoLib, data: bytes, init: int) -> None:
    assert lib.crc16(data, init) == crc16(data, init)


def test_every_message_python_cpp_python(lib: ProtoLib, codec: Codec) -> None:
    rng = random.Random(3)
    for mdef in codec.schema.firmware_messages():
        for _ in range(50):
            fields = random_fields(codec, mdef, rng)
            wire = codec.encode_frame(mdef.name, rng.randrange(256), **fields)
            back = lib.roundtrip(wire)
            assert back == wire, mdef.name
            (msg,) = codec.decode_frames(back)
            assert msg.fields == fields
    # Raw payloads (any bit pattern, also values the encoder refuses) survive too.
    for mdef in codec.schema.firmware_messages():
        payload = bytes(rng.randrange(256) for _ in range(mdef.size))
        wire = codec.frame_raw(mdef.id, 1, payload)
        assert lib.roundtrip(wire) == wire


def test_many_frames_in_one_stream(lib: ProtoLib, codec: Codec) -> None:
    rng = random.Random(4)
    msgs = codec.schema.firmware_messages()
    stream = b"".join(
        codec.encode_frame(m.name, i % 256, **random_fields(codec, m, rng))
        for i, m in enumerate(msgs * 3)
    )
    assert lib.roundtrip(stream, cap=8192) == stream


def test_roundtrip_errors(lib: ProtoLib, codec: Codec) -> None:
    assert lib.roundtrip(codec.frame_raw(0x3E, 0, b"")) == -3
    assert lib.roundtrip(codec.frame_raw(0x11, 0, b"\x00")) == -2
    assert lib.roundtrip(b"\x01\x02\x03") == b""


def test_schema_mismatch_is_rejected_by_cpp(lib: ProtoLib, codec: Codec) -> None:
    other = other_codec()
    twist = other.encode_frame("TWIST", 1, v_mm_s=10, omega_mrad_s=-10)
    hello_req = other.encode_frame("HELLO_REQUEST", 2)
    c = lib.fuzz_feed(twist + hello_req)
    assert (c["rx_frames"], c["crc_errors"], c["typed_ok"]) == (1, 1, 1)
    # A link built with the other fingerprint accepts it.
    assert lib.link_reset(255, other.schema.fingerprint16) == 0
    assert lib.link_feed(twist) == [(0x18, 1, 4)]


def test_link_tx_drops_whole_frames_and_counts(lib: ProtoLib, codec: Codec) -> None:
    tele = codec.schema.message("TELEMETRY")
    wire_size = codec.wire_size("TELEMETRY")
    cap = 2 * wire_size + wire_size // 2
    assert lib.link_reset(cap, codec.schema.fingerprint16) == 0
    payload = bytes(range(tele.size))
    sent = [lib.link_send(tele.id, payload) for _ in range(4)]
    assert sent == [True, True, False, False]  # 2 frames fit in 2.5 frames' room, a third not
    assert lib.link_tx_available() == 2 * wire_size
    assert lib.link_counters()["dropped_tx"] == 2
    # Drain in odd chunks, wrapping the ring; every frame stays whole and seq shows the gaps.
    out = b""
    for _ in range(30):
        out += lib.link_tx_pop(7)
        lib.link_send(tele.id, payload)
    out += lib.link_tx_pop(1000)
    dec = codec.decoder()
    msgs = dec.feed(out)
    assert dec.counters.crc_errors == dec.counters.framing_errors == 0
    assert len(msgs) >= 4
    assert all(m.name == "TELEMETRY" for m in msgs)
    seqs = [m.seq for m in msgs]
    assert seqs[:2] == [0, 1] and seqs[2] >= 4 and seqs == sorted(seqs)
    assert lib.link_counters()["dropped_tx"] == 4 + 30 - len(msgs)
    assert not lib.link_send(tele.id, bytes(200))  # payload above kMaxPayload


def test_link_tx_ring_full_to_the_byte(lib: ProtoLib, codec: Codec) -> None:
    # The ring's byte counts are 8 bits: the capacity is at most 255, and a ring holding exactly
    # its capacity (used = capacity, free = 0) is full, not empty.
    assert lib.link_reset(256, codec.schema.fingerprint16) == -1
    tele = codec.schema.message("TELEMETRY")
    wire_size = codec.wire_size("TELEMETRY")
    for capacity in (2 * wire_size, 3 * wire_size, 255):
        assert lib.link_reset(capacity, codec.schema.fingerprint16) == 0
        for rnd in range(3):  # around the ring at different phases
            n = capacity // wire_size
            assert all(lib.link_send(tele.id, bytes([rnd]) * tele.size) for _ in range(n))
            assert not lib.link_send(tele.id, bytes(tele.size))
            assert lib.link_tx_available() == n * wire_size
            out = lib.link_tx_pop(1000)
            assert len(out) == n * wire_size and lib.link_tx_available() == 0
            msgs = codec.decoder().feed(out)
            assert [m.name for m in msgs] == ["TELEMETRY"] * n
            if rnd == 0:  # shift the phase by a short frame
                assert lib.link_send(codec.schema.message("ARM").id, b"")
                assert len(lib.link_tx_pop(1000)) == codec.wire_size("ARM")


def test_link_rx_poll_and_overrun(lib: ProtoLib, codec: Codec) -> None:
    assert lib.link_reset(255, codec.schema.fingerprint16) == 0
    arm = codec.encode_frame("ARM", 5)
    assert lib.link_feed(arm + arm) == [(0x11, 5, 0), (0x11, 5, 0)]
    lib.link_feed_no_poll(arm + arm)  # the first frame is never collected
    c = lib.link_counters()
    assert (c["rx_frames"], c["overruns"]) == (4, 1)
    lib.link_feed_no_poll(b"\x00")
    assert lib.link_counters()["overruns"] == 2
