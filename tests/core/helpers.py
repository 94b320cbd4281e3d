"""Shared helpers of the core tests: protocol round trips and an ideal plant."""

from __future__ import annotations

import math

from fuzzydrive.native import Core
from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive.protocol import Message

MM_PER_COUNT = math.pi * 85.0 / 360.0  # default geometry: 360 counts per 85 mm wheel turn


def param_id(name: str) -> int:
    return CODEC.schema.param(name).id


class Session:
    """A core plus a host side: send commands, collect decoded replies."""

    def __init__(self, core: Core | None = None) -> None:
        self.core = core or Core()
        self.seq = 0
        self.boot = self.read()

    def send(self, name: str, **fields: int) -> list[Message]:
        self.seq = (self.seq + 1) & 0xFF
        self.core.feed(CODEC.encode_frame(name, self.seq, **fields))
        return self.read()

    def read(self) -> list[Message]:
        return CODEC.decode_frames(self.core.take_tx())

    def reply(self, name: str, **fields: int) -> Message:
        """The ACK/NACK answering this command."""
        msgs = [m for m in self.send(name, **fields) if m.name in ("ACK", "NACK")]
        assert len(msgs) == 1, msgs
        return msgs[0]


class IdealPlant:
    """Wheels move exactly at the core's commanded wheel speeds; counts are the floor of travel."""

    def __init__(self, core: Core) -> None:
        self.core = core
        self.left_mm = 0.0
        self.right_mm = 0.0

    def counts(self) -> tuple[int, int]:
        return math.floor(self.left_mm / MM_PER_COUNT), math.floor(self.right_mm / MM_PER_COUNT)

    def tick(self) -> dict[str, int]:
        self.core.step(*self.counts())
        s = self.core.state()
        self.left_mm += s["vl_target_mm_s_q10"] / 1024 * 0.02
        self.right_mm += s["vr_target_mm_s_q10"] / 1024 * 0.02
        return s
