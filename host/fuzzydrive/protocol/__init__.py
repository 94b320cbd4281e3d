"""Serial protocol: one definition (messages.toml), a Python codec and a C++ header generator."""

from fuzzydrive.protocol.codec import (
    DEFAULT,
    SCHEMA,
    CobsError,
    Codec,
    DecoderCounters,
    FrameDecoder,
    Message,
    cobs_decode,
    cobs_encode,
    crc16,
    decode_frames,
    decode_payload,
    encode_frame,
    encode_payload,
    hello_mismatch,
)
from fuzzydrive.protocol.schema import (
    FROZEN_CRC_SEED,
    Schema,
    SchemaError,
    load_schema,
    parse_schema,
)

__all__ = [
    "DEFAULT",
    "FROZEN_CRC_SEED",
    "SCHEMA",
    "CobsError",
    "Codec",
    "DecoderCounters",
    "FrameDecoder",
    "Message",
    "Schema",
    "SchemaError",
    "cobs_decode",
    "cobs_encode",
    "crc16",
    "decode_frames",
    "decode_payload",
    "encode_frame",
    "encode_payload",
    "hello_mismatch",
    "load_schema",
    "parse_schema",
]
