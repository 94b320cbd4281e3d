"""Property tests of the codec: every message round-trips, COBS agrees with the `cobs` package,
and the decoder is total (any bytes; valid frames survive garbage around them)."""

from __future__ import annotations

from cobs import cobs as cobs_ref
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzydrive.protocol import DEFAULT, Message, cobs_decode, cobs_encode
from fuzzydrive.protocol.schema import MessageDef

MESSAGES = DEFAULT.schema.messages


def fields_of(mdef: MessageDef) -> st.SearchStrategy[dict[str, int]]:
    """Valid values of every field of ``mdef``: its range, or its enumeration's values."""
    per_field: dict[str, st.SearchStrategy[int]] = {}
    for f in mdef.fields:
        if f.enum is not None:
            per_field[f.name] = st.sampled_from(
                [v.value for v in DEFAULT.schema.enums[f.enum].values]
            )
        else:
            per_field[f.name] = st.integers(f.lo, f.hi)
    return st.fixed_dictionaries(per_field)


messages = st.sampled_from(MESSAGES).flatmap(
    lambda m: st.tuples(st.just(m), st.integers(0, 255), fields_of(m))
)


@given(messages)
@settings(max_examples=500)
def test_every_message_round_trips(msg: tuple[MessageDef, int, dict[str, int]]) -> None:
    mdef, seq, fields = msg
    wire = DEFAULT.encode_frame(mdef.name, seq, **fields)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert len(wire) == DEFAULT.wire_size(mdef.name)
    (got,) = DEFAULT.decode_frames(wire)
    assert (got.name, got.msg_id, got.seq, got.fields) == (mdef.name, mdef.id, seq, fields)
    assert DEFAULT.encode(got) == wire


@given(st.binary(max_size=700))
def test_cobs_agrees_with_the_cobs_package(data: bytes) -> None:
    enc = cobs_encode(data)
    assert enc == cobs_ref.encode(data)
    assert cobs_decode(enc) == data == cobs_ref.decode(enc)


@given(st.lists(st.tuples(st.binary(max_size=40), messages), max_size=8), st.binary(max_size=40))
@settings(max_examples=300)
def test_valid_frames_survive_any_garbage_between_them(
    parts: list[tuple[bytes, tuple[MessageDef, int, dict[str, int]]]], tail: bytes
) -> None:
    """Garbage may eat at most the frame it runs into; a frame after a 0x00 always decodes."""
    stream, sent = b"", []
    for junk, (mdef, seq, fields) in parts:
        stream += junk + b"\x00" + DEFAULT.encode_frame(mdef.name, seq, **fields)
        sent.append((mdef.name, seq, fields))
    dec = DEFAULT.decoder()
    got: list[Message] = []
    for i in range(0, len(stream + tail), 7):  # in chunks, as a port delivers them
        got += dec.feed((stream + tail)[i : i + 7])
    decoded = [(m.name, m.seq, m.fields) for m in got]
    # every sent frame is there, in order; anything else decoded is from the garbage
    it = iter(decoded)
    assert all(any(d == s for d in it) for s in sent)
