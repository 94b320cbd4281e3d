"""A test-side host for the firmware in simavr: frames in, decoded messages out, by sim time."""

from __future__ import annotations

from collections.abc import Callable

from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive_sim.simavr import SimAVR

TICK_CYCLES = 320_000  # 50 Hz at 16 MHz


class FwLink:
    """Send commands to the firmware and collect what it sends, advancing simulated time."""

    def __init__(self, sim: SimAVR) -> None:
        self.sim = sim
        self.codec = DEFAULT
        self.decoder = DEFAULT.decoder()
        self.seq = 0
        self.messages: list[Message] = []
        self.hello: Message | None = None

    def pump(self) -> list[Message]:
        new = self.decoder.feed(self.sim.uart_read())
        self.messages.extend(new)
        return new

    def run_ms(self, ms: float) -> list[Message]:
        """Run ``ms`` of simulated time (in 1 ms slices); the messages received meanwhile."""
        out: list[Message] = []
        for _ in range(max(1, round(ms))):
            self.sim.run(16_000)
            out.extend(self.pump())
        return out

    def wait_for(self, pred: Callable[[Message], bool], timeout_ms: float = 500) -> Message:
        """Run until a message satisfying ``pred`` arrives (AssertionError on timeout)."""
        for _ in range(max(1, round(timeout_ms))):
            self.sim.run(16_000)
            for m in self.pump():
                if pred(m):
                    return m
        raise AssertionError(f"no matching message within {timeout_ms} ms")

    def boot(self, timeout_ms: float = 500) -> Message:
        self.hello = self.wait_for(lambda m: m.name == "HELLO", timeout_ms)
        return self.hello

    def send(self, name: str, /, **fields: int) -> int:
        """Queue a command; returns its sequence number."""
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFF
        self.sim.uart_write(self.codec.encode_frame(name, seq, **fields))
        return seq

    def command(self, name: str, /, timeout_ms: float = 200, **fields: int) -> Message:
        """Send a command and return its ACK or NACK."""
        seq = self.send(name, **fields)
        mid = self.codec.message_def(name).id
        return self.wait_for(
            lambda m: m.name in ("ACK", "NACK") and m["seq"] == seq and m["msg_id"] == mid,
            timeout_ms,
        )

    def ack(self, name: str, /, **fields: int) -> None:
        r = self.command(name, **fields)
        assert r.name == "ACK", f"{name}: {r.name} {r.fields}"

    def telemetry(self, timeout_ms: float = 100) -> Message:
        return self.wait_for(lambda m: m.name == "TELEMETRY", timeout_ms)

    def diag(self, timeout_ms: float = 600) -> Message:
        """The next TELEMETRY_DIAG (every 25 ticks by default, or on a change of state)."""
        return self.wait_for(lambda m: m.name == "TELEMETRY_DIAG", timeout_ms)

    def set_param(self, name: str, value: int) -> None:
        self.ack("PARAM_SET", id=self.param_id(name), value=value)

    def without_encoders(self) -> None:
        """Turn the stall fault off, for a test that drives the motors with the encoders idle
        (it would otherwise stop them, rightly, after stall_time)."""
        self.set_param("stall_time", 0)

    def status(self) -> Message:
        self.send("STATUS_REQUEST")
        return self.wait_for(lambda m: m.name == "STATUS")

    def param_id(self, name: str) -> int:
        return self.codec.schema.param(name).id

    def stream_twist(self, v_mm_s: int, omega_mrad_s: int, ms: float, period_ms: int = 100) -> None:
        """Stream TWIST every ``period_ms`` for ``ms`` (as a joystick host would)."""
        for _ in range(max(1, round(ms / period_ms))):
            self.send("TWIST", v_mm_s=v_mm_s, omega_mrad_s=omega_mrad_s)
            self.run_ms(period_ms)
