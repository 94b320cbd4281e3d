"""The link layer of the host tools: HELLO, schema check, commands, NACKs, port choice."""

from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path

import pytest
import serial.tools.list_ports

from fuzzydrive.client import (
    CommandRefused,
    Connection,
    NoHello,
    PortError,
    PortLost,
    SchemaMismatch,
    choose_port,
    ensure_sim_scheme,
    open_port,
)
from fuzzydrive.client import port as port_mod
from fuzzydrive.protocol import DEFAULT, SCHEMA
from fuzzydrive.session import TrajectorySpec
from tests.tools.craftedport import CraftedPort
from tests.tools.simbot import SimBot
from tests.waiting import wait_until


def crafted_hello(protocol_version: int, schema_hash: int) -> bytes:
    """A HELLO from a firmware built from another definition (frozen layout and seed)."""
    return DEFAULT.encode_frame(
        "HELLO",
        0,
        fw_major=9,
        fw_minor=8,
        fw_patch=7,
        protocol_version=protocol_version,
        schema_hash=schema_hash,
        gain_table_hash=0x1234,
        loop_rate_hz=50,
        reset_cause=1,
        flags=0,
        build_flags=1,
    )


def test_hello_status_and_commands(bot: SimBot) -> None:
    with Connection(str(bot.link)) as c:
        assert c.hello is not None and c.hello["schema_hash"] == SCHEMA.hash32
        st = c.status()
        assert st.name == "STATUS" and int(st["state"]) == 0
        kp = SCHEMA.param("kp_base")
        assert c.param_get(kp.id)["value"] == kp.default
        assert c.param_set(kp.id, 2500)["value"] == 2500
        with pytest.raises(CommandRefused) as info:
            c.param_set(kp.id, kp.max + 1)
        assert info.value.code_name == "out_of_range"
        assert "never clamped" in str(info.value)
        with pytest.raises(CommandRefused) as info:
            c.command("START_TRAJECTORY", **TrajectorySpec("circle", 0.2, 0.5).wire_fields())
        assert info.value.code_name == "not_armed"
        # nothing received while commands waited is lost: the telemetry sequence is complete
        t = [int(m["t_ms"]) for m in c.poll() if m.name == "TELEMETRY"]
        assert t and all(b - a == 20 for a, b in itertools.pairwise(t))
        assert c.stats.lost_frames == 0


@pytest.mark.parametrize(
    ("version", "advice"),
    [
        (SCHEMA.protocol_version + 1, "update the host tools"),
        (SCHEMA.protocol_version - 1, "rebuild and flash"),
        (SCHEMA.protocol_version, "same commit"),
    ],
)
def test_schema_mismatch_refused_on_a_real_pty(
    tmp_path: Path, version: int, advice: str, capsys: pytest.CaptureFixture[str]
) -> None:
    hello = crafted_hello(version, SCHEMA.hash32 ^ 0x5A5A5A5A)
    with CraftedPort(link=tmp_path / "old", reply=hello):  # answers anything with that HELLO
        with pytest.raises(SchemaMismatch) as info:
            Connection(str(tmp_path / "old"), hello_timeout=2).open()
        assert advice in str(info.value)
        from tests.tools.helpers import run_cli

        assert run_cli(["info", "--port", str(tmp_path / "old")]) == 2
        err = capsys.readouterr().err
        assert "refusing" in err and advice in err and "Traceback" not in err


def _hello_frame(seq: int, flags: int) -> bytes:
    """This definition's HELLO with sequence number ``seq`` and HelloFlags ``flags``."""
    return DEFAULT.encode_frame(
        "HELLO",
        seq,
        fw_major=1,
        fw_minor=0,
        fw_patch=0,
        protocol_version=SCHEMA.protocol_version,
        schema_hash=SCHEMA.hash32,
        gain_table_hash=0x1234,
        loop_rate_hz=50,
        reset_cause=1,
        flags=flags,
        build_flags=1,
    )


def _telemetry_frame(seq: int) -> bytes:
    names = [f.name for f in SCHEMA.message("TELEMETRY").fields]
    return DEFAULT.encode_frame("TELEMETRY", seq, **dict.fromkeys(names, 0))


@pytest.mark.parametrize(("second_hello", "lost"), [("reply", 4), ("boot", 2)])
def test_a_reply_hello_does_not_restart_the_loss_count(second_hello: str, lost: int) -> None:
    # Frames 7, 8 (before a TELEMETRY) and 10, 11 (before a HELLO) never arrive. A HELLO that
    # answers a HELLO_REQUEST (this host's or another client's) is one more frame in sequence,
    # so the two lost before it count; only a boot HELLO (no reply flag) restarts the count.
    reply = DEFAULT.enums["HelloFlags"]["REPLY"]
    stream = (
        _hello_frame(5, reply)
        + _telemetry_frame(6)
        + _telemetry_frame(9)
        + _hello_frame(12, reply if second_hello == "reply" else 0)
        + _telemetry_frame(13)
    )
    with CraftedPort(reply=stream) as port, Connection(port.path, hello_timeout=2) as c:
        seen: list[str] = []
        wait_until(
            lambda: seen.extend(m.name for m in c.poll()) or seen.count("TELEMETRY") >= 3,
            "the three TELEMETRY frames",
        )
        assert seen.count("HELLO") == 1  # the second one: the first answered open()
        assert c.stats.lost_frames == lost


def test_no_hello_is_a_clear_error() -> None:
    # a real pty on which nothing ever answers
    with CraftedPort(reply=None) as silent, pytest.raises(NoHello, match="no HELLO"):
        Connection(silent.path, hello_timeout=0.4).open()


def test_port_choice(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    class Info:
        def __init__(self, device: str, vid: int | None, pid: int | None) -> None:
            self.device, self.vid, self.pid, self.description = device, vid, pid, "USB"

    monkeypatch.setattr(serial.tools.list_ports, "comports", lambda: [])
    with pytest.raises(PortError, match="no Arduino found"):
        choose_port(None)
    monkeypatch.setattr(
        serial.tools.list_ports,
        "comports",
        lambda: [
            Info("/dev/ttyS0", None, None),
            Info("/dev/ttyUSB3", 0x1A86, 0x7523),
            Info("/dev/ttyACM0", 0x2341, 0x0043),
        ],
    )
    assert choose_port(None, sys.stderr) == "/dev/ttyACM0"
    err = capsys.readouterr().err
    assert "/dev/ttyACM0" in err and "Uno" in err and "1 other" in err
    assert choose_port("loop://") == "loop://"


def test_sim_scheme_missing_is_explained(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "fuzzydrive_sim", None)
    monkeypatch.setitem(sys.modules, "fuzzydrive_sim.urls", None)
    monkeypatch.setitem(port_mod._sim_state, "registered", False)
    with pytest.raises(PortError, match="simulator package fuzzydrive_sim"):
        ensure_sim_scheme()
    with pytest.raises(PortError, match="sim://"):
        open_port("sim://?seed=1")


def test_loop_url_opens() -> None:
    p = open_port("loop://")
    p.write(b"abc")
    assert p.read(3) == b"abc"
    p.close()


def test_torn_first_frame_is_not_a_link_error() -> None:
    import serial

    hello = crafted_hello(SCHEMA.protocol_version, SCHEMA.hash32)
    p = serial.serial_for_url("loop://", timeout=0.05)
    p.write(hello[7:] + hello)  # connected mid-frame: the tail of one, then a whole frame
    c = Connection("loop://", port=p, hello_timeout=1)
    assert c.open()["fw_major"] == 9
    assert c.summary()["crc_errors"] == 0 and c.summary()["framing_errors"] == 0
    p.write(hello[:-3] + b"\x00")  # a damaged frame later is counted
    c.poll(0.1)
    s = c.summary()
    assert s["crc_errors"] + s["framing_errors"] == 1
    c.close()


def test_a_second_client_on_the_same_port_is_refused(
    bot: SimBot, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two readers on one tty split its bytes (each sees 'port lost'): the second is refused."""
    from tests.tools.helpers import run_cli

    with Connection(str(bot.link)) as first:
        with pytest.raises(PortError, match="in use by another program"):
            Connection(str(bot.link), hello_timeout=1).open()
        assert run_cli(["info", "--port", str(bot.link), "--hello-timeout", "1"]) == 2
        err = capsys.readouterr().err
        assert "in use by another program" in err and "Traceback" not in err
        assert first.status()["state"] == 0  # the first client was not disturbed
        assert first.summary()["crc_errors"] == 0 and first.stats.port_lost == 0
    with Connection(str(bot.link)) as again:  # free again once the first has closed it
        assert again.status()["state"] == 0


@pytest.mark.slow
def test_lost_requests_answered_by_a_message_are_sent_again(bot: SimBot) -> None:
    """PARAM_GET, STATUS_REQUEST, HELLO_REQUEST are retried like ACKed commands when lost.

    A torn frame on the line (noise, a client killed mid-write) merges with the next frame,
    which the robot then drops as damaged: only a second request gets an answer.
    """
    kp = SCHEMA.param("kp_base")
    with Connection(str(bot.link)) as c:
        for ask in (lambda: c.param_get(kp.id), c.status, c.hello_request):
            c.port.write(b"\x07\x20\x01")  # no delimiter: swallows the next frame
            reply = ask()
            assert reply.name in ("PARAM_VALUE", "STATUS", "HELLO")
        c.port.write(b"\x07\x20\x01")
        assert c.param_set(kp.id, 2100)["value"] == 2100  # an ACKed command was already retried


def test_first_command_after_open_survives_a_torn_frame_left_on_the_line(bot: SimBot) -> None:
    """A previous client (or a glitch at open) left half a frame in the robot's decoder.

    ARM is not retried (not safe to repeat), so the host resynchronises the robot's decoder
    with a 0x00 before its first frame (docs/protocol.md: a sender may do so).
    """
    import serial

    with serial.Serial(str(bot.link), 115200, exclusive=True) as other:
        other.write(b"\x07\x20\x01")  # killed mid-frame, once the robot has the bytes
        wait_until(lambda: bot.server.stats.bytes_in >= 3, "the torn frame at the robot")
    with Connection(str(bot.link)) as c:
        assert c.command("ARM").name == "ACK"
        assert c.command("DISARM").name == "ACK"


def test_an_error_inside_the_with_block_disarms_the_robot(bot: SimBot) -> None:
    """A script's exception must not leave the robot it armed driving (port still open)."""
    with pytest.raises(RuntimeError, match="script bug"), Connection(str(bot.link)) as c:
        c.command("ARM")
        c.command("TWIST", v_mm_s=200, omega_mrad_s=0)
        assert bot.core_state()["state"] == 1
        raise RuntimeError("script bug")
    assert bot.core_state()["state"] == 0
    with Connection(str(bot.link)) as c:  # without an error nothing is sent on the way out
        # silent afterwards, on purpose: the host timeout would disarm it after 1 s of robot time
        c.command("PARAM_SET", id=DEFAULT.schema.param("host_timeout").id, value=0)
        c.command("ARM")
    ticks = len(bot.sent)
    wait_until(lambda: len(bot.sent) >= ticks + 20, "20 more ticks of the robot")
    assert bot.core_state()["state"] == 1


def test_a_lost_bare_pty_is_not_reopened(tmp_path: Path) -> None:
    """/dev/pts/N of a server that closed it never returns, and its number is soon another
    program's pty: reopening it would talk to (or steal the bytes of) a stranger."""
    bot = SimBot(link=tmp_path / "robot").start()
    bare = bot.server.port
    assert port_mod.is_bare_pty(bare) and not port_mod.is_bare_pty(str(bot.link))
    c = Connection(bare)
    c.open()
    bot.stop()
    t0 = time.monotonic()
    with pytest.raises(PortLost, match="does not return once its server closed it"):
        c.reopen(give_up_at=time.monotonic() + 60)
    assert time.monotonic() - t0 < 5  # at once, not after trying until give_up_at
