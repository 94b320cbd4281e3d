"""Frame codec of the serial protocol: COBS, CRC-16, typed messages, a streaming decoder."""

from __future__ import annotations

import binascii
import enum
import operator
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import cast

from fuzzydrive.protocol.schema import FROZEN_CRC_SEED, EnumDef, MessageDef, Schema, load_schema

#: Bytes of a decoded frame around the payload: msg_id, seq before; crc16 after.
FRAME_OVERHEAD = 4

#: struct format character of each (size, signed) wire type (little-endian, no padding).
_STRUCT_CODES = {(1, False): "B", (1, True): "b", (2, False): "H", (2, True): "h",
                 (4, False): "I", (4, True): "i", (8, False): "Q", (8, True): "q"}  # fmt: skip


def payload_struct(mdef: MessageDef) -> struct.Struct:
    """The precompiled little-endian layout of a message's payload, fields in definition order."""
    return struct.Struct("<" + "".join(_STRUCT_CODES[f.size, f.signed] for f in mdef.fields))


class CobsError(ValueError):
    """A byte string is not a valid COBS encoding."""


def crc16(data: bytes, init: int) -> int:
    """CRC-16/CCITT, non-reflected, poly 0x1021 (``binascii.crc_hqx``) from ``init``."""
    return binascii.crc_hqx(data, init)


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode ``data`` (no zero bytes in the result, no delimiter appended).

    Classic form: a zero-free run of 254 bytes is emitted as a 0xFF block; the encoding always
    ends with the block of the bytes after the last zero (``b"\\x01"`` for empty data).
    """
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Decode one COBS block sequence (without the 0x00 delimiter).

    Raises
    ------
    CobsError
        On a zero byte or a block running past the end.
    """
    out = bytearray()
    i = 0
    n = len(data)
    if n == 0:
        raise CobsError("empty")
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError(f"zero byte at {i}")
        end = i + code
        if end > n:
            raise CobsError(f"block at {i} runs past the end")
        chunk = data[i + 1 : end]
        if 0 in chunk:
            raise CobsError("zero byte inside a block")
        out += chunk
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


@dataclass
class Message:
    """A decoded (or to-be-encoded) message.

    Attributes
    ----------
    name : str
        Message name, e.g. ``"TELEMETRY"``.
    msg_id : int
        Message id.
    seq : int
        Frame sequence number (0..255).
    fields : dict[str, int]
        Field values in their wire units (enum fields as IntEnum members when known).
    """

    name: str
    msg_id: int
    seq: int
    fields: dict[str, int]

    def __getitem__(self, key: str) -> int:
        return self.fields[key]


@dataclass
class DecoderCounters:
    """Counters of a FrameDecoder, named as the C++ link's (see docs/protocol.md)."""

    rx_frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    overruns: int = 0
    unknown_messages: int = 0
    length_errors: int = 0


def _make_int_enum(edef: EnumDef) -> type[enum.IntEnum]:
    """IntEnum of a definition enum; members UPPER_CASE (bit sets too: combine with ``|``)."""
    members = [(v.name.upper(), v.value) for v in edef.values]
    factory = cast(Callable[..., type[enum.IntEnum]], enum.IntEnum)
    return factory(edef.name, members)


class Codec:
    """Encoder/decoder for one schema (the packaged one by default).

    Parameters
    ----------
    schema : Schema, optional
        Definition to use; default: the packaged messages.toml.

    Attributes
    ----------
    enums : dict[str, type[IntEnum]]
        The definition's enumerations, e.g. ``enums["NackCode"]["BAD_STATE"]`` (= 5).
    max_frame : int
        Largest decoded frame [bytes] (all messages, simulator-only included).

    Examples
    --------
    >>> from fuzzydrive.protocol import DEFAULT
    >>> wire = DEFAULT.encode_frame("TWIST", 7, v_mm_s=200, omega_mrad_s=-100)
    >>> [(m.name, m.seq, m["v_mm_s"]) for m in DEFAULT.decode_frames(wire)]
    [('TWIST', 7, 200)]
    """

    def __init__(self, schema: Schema | None = None) -> None:
        self.schema = schema if schema is not None else load_schema()
        self.enums: dict[str, type[enum.IntEnum]] = {
            name: _make_int_enum(e) for name, e in self.schema.enums.items()
        }
        self._by_id = {m.id: m for m in self.schema.messages}
        self._by_name = {m.name: m for m in self.schema.messages}
        #: One precompiled layout per message (the only place payload bytes are laid out).
        self.structs: dict[int, struct.Struct] = {
            m.id: payload_struct(m) for m in self.schema.messages
        }
        self._names = {m.id: tuple(f.name for f in m.fields) for m in self.schema.messages}
        self._enum_fields = {
            m.id: tuple((i, self.enums[f.enum]) for i, f in enumerate(m.fields) if f.enum)
            for m in self.schema.messages
        }
        self.max_frame = self.schema.max_payload(include_sim=True) + FRAME_OVERHEAD

    def message_def(self, name_or_id: str | int) -> MessageDef:
        """Definition of a message by name or id; KeyError if unknown."""
        m = self._by_name.get(name_or_id) if isinstance(name_or_id, str) else None
        if m is None and isinstance(name_or_id, int):
            m = self._by_id.get(name_or_id)
        if m is None:
            raise KeyError(name_or_id)
        return m

    def encode_payload(self, name: str, /, **fields: int) -> bytes:
        """Payload bytes of message ``name``; every field must be given.

        Raises
        ------
        KeyError
            Unknown message.
        ValueError
            A missing or unknown field, or a value outside its range (the message names the
            field and the range).
        """
        mdef = self.message_def(name)
        missing = [f.name for f in mdef.fields if f.name not in fields]
        extra = sorted(set(fields) - {f.name for f in mdef.fields})
        if missing or extra:
            raise ValueError(f"{name}: missing fields {missing}, unknown fields {extra}")
        values: list[int] = []
        for f in mdef.fields:
            value = fields[f.name]
            if isinstance(value, bool) or not hasattr(value, "__index__"):
                raise ValueError(f"{name}.{f.name}: expected int, got {type(value).__name__}")
            value = operator.index(value)  # an int, or a numpy integer as the int it is
            if not f.lo <= value <= f.hi:
                raise ValueError(f"{name}.{f.name} = {value} outside [{f.lo}, {f.hi}]")
            if f.enum is not None and value not in self.schema.enums[f.enum].by_value():
                raise ValueError(f"{name}.{f.name} = {value} is not a {f.enum} value")
            values.append(value)
        return self.structs[mdef.id].pack(*values)

    def packer(self, name: str) -> Callable[..., bytes]:
        """A fast frame encoder for message ``name``: ``pack(seq, *values)`` -> wire bytes.

        The values come in definition order and are checked against their wire types only
        (``struct.error`` outside them), not against narrower ranges or enumerations: for a
        sender that produces valid values itself, e.g. the simulator's ground truth each tick.
        """
        mdef = self.message_def(name)
        pack, frame_raw, msg_id = self.structs[mdef.id].pack, self.frame_raw, mdef.id

        def encode(seq: int, *values: int) -> bytes:
            return frame_raw(msg_id, seq, pack(*values))

        return encode

    def decode_payload(self, msg_id: int, seq: int, payload: bytes) -> Message:
        """Typed message from a payload; KeyError for an unknown id, ValueError on bad length."""
        mdef = self._by_id[msg_id]
        layout = self.structs[msg_id]
        if len(payload) != layout.size:
            raise ValueError(f"{mdef.name}: payload {len(payload)} bytes, expected {mdef.size}")
        raw = list(layout.unpack(payload))
        for i, cls in self._enum_fields[msg_id]:
            if raw[i] in cls._value2member_map_:
                raw[i] = cls(raw[i])
        return Message(mdef.name, msg_id, seq, dict(zip(self._names[msg_id], raw, strict=True)))

    def frame_raw(self, msg_id: int, seq: int, payload: bytes, seed: int | None = None) -> bytes:
        """Wire bytes (COBS + trailing 0x00) of a frame; ``seed`` overrides the CRC seed."""
        if not 0 <= seq <= 255 or not 0 <= msg_id <= 255:
            raise ValueError("msg_id and seq must be 0..255")
        body = bytes([msg_id, seq]) + payload
        crc = crc16(body, self.schema.crc_seed(msg_id) if seed is None else seed)
        return cobs_encode(body + crc.to_bytes(2, "little")) + b"\x00"

    def encode_frame(self, msg_name: str, seq: int, /, **fields: int) -> bytes:
        """Wire bytes of message ``msg_name`` with sequence number ``seq`` (ends with 0x00)."""
        mdef = self.message_def(msg_name)
        return self.frame_raw(mdef.id, seq, self.encode_payload(msg_name, **fields))

    def encode(self, msg: Message) -> bytes:
        """Wire bytes of a Message."""
        return self.encode_frame(msg.name, msg.seq, **msg.fields)

    def decoder(self, seed: int | None = None) -> FrameDecoder:
        """A new streaming decoder for this schema."""
        return FrameDecoder(self, seed)

    def decode_frames(self, data: bytes) -> list[Message]:
        """All messages in ``data`` (a fresh decoder; errors are counted and dropped)."""
        return self.decoder().feed(data)

    def wire_size(self, msg_name: str) -> int:
        """Bytes on the wire of a frame of ``msg_name`` (COBS overhead and delimiter included).

        Exact for payloads below 250 bytes: COBS adds one code byte per started 254-byte run.
        """
        n = self.message_def(msg_name).size + FRAME_OVERHEAD
        return n + 1 + n // 254 + 1


@dataclass
class FrameDecoder:
    """Streaming decoder: bytes in, messages out; total on any input.

    The same state machine as the C++ ``fd::Link`` receive path, so both count alike: bytes up
    to a 0x00 are one frame (back-to-back delimiters are idle, not errors); a truncated COBS
    block or a frame shorter than 4 bytes counts a framing error; a decoded frame longer than
    ``codec.max_frame`` an overrun; a CRC mismatch a CRC error. Only frames with a valid CRC
    are returned; among those, unknown ids and wrong lengths are counted, not returned.

    Parameters
    ----------
    codec : Codec
        Schema to decode with.
    seed : int, optional
        CRC seed for non-frozen messages (default: the schema's fingerprint).
    """

    codec: Codec
    seed: int | None = None
    counters: DecoderCounters = field(default_factory=DecoderCounters)
    _buf: bytearray = field(default_factory=bytearray)
    _code: int = 0
    _left: int = 0
    _started: bool = False
    _oversize: bool = False

    def feed(self, data: Iterable[int] | bytes) -> list[Message]:
        """Feed bytes; return the messages completed by them."""
        out: list[Message] = []
        limit = self.codec.max_frame
        buf = self._buf
        for b in bytes(data):
            if b == 0:
                msg = self._end()
                if msg is not None:
                    out.append(msg)
                buf.clear()
                self._code = self._left = 0
                self._started = self._oversize = False
                continue
            self._started = True
            if self._oversize:
                continue
            if self._left == 0:  # code byte
                zero_before = self._code not in (0, 255)
                self._code = b
                self._left = b - 1
                if not zero_before:
                    continue
                value = 0
            else:
                value = b
                self._left -= 1
            if len(buf) >= limit:
                self._oversize = True
            else:
                buf.append(value)
        return out

    def _end(self) -> Message | None:
        c = self.counters
        if not self._started:
            return None
        if self._oversize:
            c.overruns += 1
            return None
        frame = bytes(self._buf)
        if self._left != 0 or len(frame) < FRAME_OVERHEAD:
            c.framing_errors += 1
            return None
        msg_id, seq = frame[0], frame[1]
        body, crc = frame[:-2], int.from_bytes(frame[-2:], "little")
        seed = self.codec.schema.crc_seed(msg_id)
        if self.seed is not None and seed != FROZEN_CRC_SEED:
            seed = self.seed
        if crc16(body, seed) != crc:
            c.crc_errors += 1
            return None
        c.rx_frames += 1
        try:
            return self.codec.decode_payload(msg_id, seq, frame[2:-2])
        except KeyError:
            c.unknown_messages += 1
        except ValueError:
            c.length_errors += 1
        return None


def hello_mismatch(hello: Message, schema: Schema) -> str | None:
    """Explain why a firmware's HELLO does not match ``schema``, naming the side to update.

    Returns None when the schema hashes agree (the two ends can talk).
    """
    fw_hash, fw_version = hello["schema_hash"], hello["protocol_version"]
    if fw_hash == schema.hash32:
        return None
    fw = f"firmware {hello['fw_major']}.{hello['fw_minor']}.{hello['fw_patch']}"
    ours = f"protocol v{schema.protocol_version}, schema 0x{schema.hash32:08X}"
    theirs = f"protocol v{fw_version}, schema 0x{fw_hash:08X}"
    if fw_version > schema.protocol_version:
        advice = "the firmware is newer: update the host tools (fuzzydrive)"
    elif fw_version < schema.protocol_version:
        advice = "the firmware is older: rebuild and flash it from this version"
    else:
        advice = (
            "same protocol version but different definitions: build firmware and host tools "
            "from the same commit (and flash)"
        )
    return f"{fw} speaks {theirs}, this host {ours}; {advice}"


#: Codec of the packaged definition.
DEFAULT = Codec()
SCHEMA = DEFAULT.schema
_HELLO_REPLY = int(DEFAULT.enums["HelloFlags"]["REPLY"])


def is_boot_hello(msg: Message) -> bool:
    """Whether ``msg`` is the HELLO a firmware sends as it starts (its frame sequence restarts).

    A HELLO that answers a HELLO_REQUEST (anyone's: another client on a shared link too) has
    HelloFlags.reply set and is one more frame of the running sequence. Firmware older than
    protocol 3 never sets the bit, so each of its HELLOs reads as a boot HELLO.
    """
    return msg.name == "HELLO" and not int(msg["flags"]) & _HELLO_REPLY


encode_frame = DEFAULT.encode_frame
encode_payload = DEFAULT.encode_payload
decode_payload = DEFAULT.decode_payload
decode_frames = DEFAULT.decode_frames


def enum_name(enum: str, value: int, schema: Schema = SCHEMA) -> str:
    """The name of ``value`` in the definition's enumeration ``enum`` (``?N`` if none)."""
    return schema.enums[enum].by_value().get(int(value), f"?{int(value)}")


def bits_names(enum: str, value: int, schema: Schema = SCHEMA) -> list[str]:
    """The names of the bits set in ``value`` of the bit-set enumeration ``enum``."""
    return [v.name for v in schema.enums[enum].values if int(value) & v.value]
