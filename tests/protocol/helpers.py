"""Helpers of the protocol tests: random valid field values and a ctypes view of fd_proto_*."""

from __future__ import annotations

import ctypes
import random
import tomllib

from fuzzydrive.protocol import Codec
from fuzzydrive.protocol.schema import MessageDef, build_schema, definition_text


def other_codec() -> Codec:
    """A codec of a different definition with the same layouts (a NACK code added): a peer built
    from another version of messages.toml."""
    raw = tomllib.loads(definition_text())
    raw["enums"]["NackCode"]["values"].append({"name": "zz_other_version", "value": 250})
    return Codec(build_schema(raw))


def random_fields(codec: Codec, mdef: MessageDef, rng: random.Random) -> dict[str, int]:
    """Valid random values for every field of ``mdef`` (extremes included often)."""
    out: dict[str, int] = {}
    for f in mdef.fields:
        if f.enum is not None:
            out[f.name] = rng.choice([v.value for v in codec.schema.enums[f.enum].values])
        else:
            zero = 0 if f.lo <= 0 <= f.hi else f.lo
            picks = [f.lo, f.hi, zero, rng.randint(f.lo, f.hi), rng.randint(f.lo, f.hi)]
            out[f.name] = rng.choice(picks)
    return out


class Counters(ctypes.Structure):
    """struct fd_proto_counters."""

    _fields_ = [
        (name, ctypes.c_uint32)
        for name in (
            "rx_frames",
            "crc_errors",
            "framing_errors",
            "overruns",
            "dropped_tx",
            "typed_ok",
            "typed_bad",
            "unknown_id",
        )
    ]

    def as_dict(self) -> dict[str, int]:
        return {name: int(getattr(self, name)) for name, _ in self._fields_}


class Info(ctypes.Structure):
    """struct fd_proto_info_t."""

    _fields_ = [
        ("schema_hash32", ctypes.c_uint32),
        ("fingerprint16", ctypes.c_uint16),
        ("protocol_version", ctypes.c_uint16),
        ("frozen_seed", ctypes.c_uint16),
        ("max_payload", ctypes.c_uint8),
        ("max_frame", ctypes.c_uint8),
        ("max_wire_frame", ctypes.c_uint8),
        ("param_count", ctypes.c_uint8),
    ]


class ProtoLib:
    """Typed wrapper of the fd_proto_* entry points of the host library."""

    def __init__(self, cdll: ctypes.CDLL) -> None:
        u8p = ctypes.POINTER(ctypes.c_uint8)
        self._lib = cdll
        sig = {
            "fd_proto_info": (None, [ctypes.POINTER(Info)]),
            "fd_proto_crc16": (
                ctypes.c_uint16,
                [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint16],
            ),
            "fd_proto_payload_size": (ctypes.c_int, [ctypes.c_uint8]),
            "fd_proto_param_info": (ctypes.c_int, [ctypes.c_uint8, ctypes.POINTER(ctypes.c_int32)]),
            "fd_proto_roundtrip": (
                ctypes.c_int,
                [ctypes.c_char_p, ctypes.c_size_t, u8p, ctypes.c_size_t],
            ),
            "fd_proto_fuzz_feed": (
                ctypes.c_uint32,
                [ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(Counters)],
            ),
            "fd_proto_link_reset": (ctypes.c_int, [ctypes.c_uint16, ctypes.c_uint16]),
            "fd_proto_link_feed": (
                ctypes.c_uint32,
                [ctypes.c_char_p, ctypes.c_size_t, u8p, ctypes.c_size_t],
            ),
            "fd_proto_link_feed_no_poll": (None, [ctypes.c_char_p, ctypes.c_size_t]),
            "fd_proto_link_send": (ctypes.c_int, [ctypes.c_uint8, ctypes.c_char_p, ctypes.c_uint8]),
            "fd_proto_link_tx_available": (ctypes.c_uint16, []),
            "fd_proto_link_tx_pop": (ctypes.c_uint16, [u8p, ctypes.c_uint16]),
            "fd_proto_link_counters": (None, [ctypes.POINTER(Counters)]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(cdll, name)
            fn.restype = res
            fn.argtypes = args

    def info(self) -> Info:
        out = Info()
        self._lib.fd_proto_info(ctypes.byref(out))
        return out

    def crc16(self, data: bytes, init: int) -> int:
        return int(self._lib.fd_proto_crc16(data, len(data), init))

    def payload_size(self, msg_id: int) -> int:
        return int(self._lib.fd_proto_payload_size(msg_id))

    def param_info(self, index: int) -> tuple[int, list[int]]:
        arr = (ctypes.c_int32 * 5)()
        rc = int(self._lib.fd_proto_param_info(index, arr))
        return rc, list(arr)

    def roundtrip(self, wire: bytes, cap: int = 4096) -> int | bytes:
        buf = (ctypes.c_uint8 * cap)()
        n = int(self._lib.fd_proto_roundtrip(wire, len(wire), buf, cap))
        return n if n < 0 else bytes(buf[:n])

    def fuzz_feed(self, data: bytes) -> dict[str, int]:
        c = Counters()
        self._lib.fd_proto_fuzz_feed(data, len(data), ctypes.byref(c))
        return c.as_dict()

    def link_reset(self, tx_capacity: int, fingerprint: int) -> int:
        return int(self._lib.fd_proto_link_reset(tx_capacity, fingerprint))

    def link_feed(self, data: bytes) -> list[tuple[int, int, int]]:
        cap = 3 * (len(data) + 1)
        buf = (ctypes.c_uint8 * cap)()
        n = int(self._lib.fd_proto_link_feed(data, len(data), buf, cap))
        return [(buf[3 * i], buf[3 * i + 1], buf[3 * i + 2]) for i in range(n)]

    def link_feed_no_poll(self, data: bytes) -> None:
        self._lib.fd_proto_link_feed_no_poll(data, len(data))

    def link_send(self, msg_id: int, payload: bytes) -> bool:
        return bool(self._lib.fd_proto_link_send(msg_id, payload, len(payload)))

    def link_tx_available(self) -> int:
        return int(self._lib.fd_proto_link_tx_available())

    def link_tx_pop(self, cap: int) -> bytes:
        buf = (ctypes.c_uint8 * cap)()
        n = int(self._lib.fd_proto_link_tx_pop(buf, cap))
        return bytes(buf[:n])

    def link_counters(self) -> dict[str, int]:
        c = Counters()
        self._lib.fd_proto_link_counters(ctypes.byref(c))
        return c.as_dict()
