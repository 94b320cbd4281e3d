"""Parameters: refused out-of-range values (directly and as NACKs), EEPROM block round trip,
CRC/version mismatch -> defaults."""

from __future__ import annotations

import ctypes

from fuzzydrive.native import Core
from fuzzydrive.protocol import DEFAULT as CODEC

from .helpers import Session, param_id


def test_table_matches_definition(lib: ctypes.CDLL) -> None:
    out = (ctypes.c_int32 * 5)()
    assert lib.fd_params_count() == len(CODEC.schema.params)
    for i, p in enumerate(CODEC.schema.params):
        lib.fd_params_info(i, out)
        assert (out[0], out[2], out[3], out[4]) == (p.id, p.min, p.max, p.default)


def test_out_of_range_refused_directly() -> None:
    core = Core()
    pid = param_id("kp_base")
    before = core.param_get(pid)
    assert core.param_set(pid, 30001) == 2
    assert core.param_set(pid, -1) == 2
    assert core.param_get(pid) == before
    assert core.param_set(250, 0) == 1
    assert core.param_set(pid, 2500) == 0 and core.param_get(pid) == 2500


def test_out_of_range_nacked_via_protocol() -> None:
    s = Session()
    pid = param_id("wheel_diameter")
    r = s.reply("PARAM_SET", id=pid, value=10)
    assert r.name == "NACK" and r["code"] == 4  # out_of_range
    assert s.core.param_get(pid) == 85000
    assert s.reply("PARAM_SET", id=222, value=1)["code"] == 3  # bad_param_id
    msgs = s.send("PARAM_SET", id=pid, value=86000)
    assert [m.name for m in msgs] == ["ACK", "PARAM_VALUE"]
    assert msgs[1]["value"] == 86000 and msgs[1]["max_value"] == 300000
    got = s.send("PARAM_GET", id=pid)
    assert got[0].name == "PARAM_VALUE" and got[0]["value"] == 86000


def test_save_load_roundtrip() -> None:
    s = Session()
    pid = param_id("ki_base")
    s.reply("PARAM_SET", id=pid, value=777)
    assert s.reply("PARAM_SAVE").name == "ACK"
    fresh = Session(Core(eeprom=s.core.eeprom))  # the same robot restarted: boots from EEPROM
    assert fresh.core.param_get(pid) == 777
    assert fresh.core.state()["param_source"] == 1
    assert not fresh.boot[0]["flags"] & 0x01
    assert fresh.reply("PARAM_RESET").name == "ACK"
    assert fresh.core.param_get(pid) == 500
    assert fresh.reply("PARAM_LOAD").name == "ACK"
    assert fresh.core.param_get(pid) == 777


def test_save_refused_while_armed_and_on_write_failure(lib: ctypes.CDLL) -> None:
    s = Session()
    s.core.step(0, 0)
    s.reply("ARM")
    assert s.reply("PARAM_SAVE")["code"] == 8  # busy
    s.reply("DISARM")
    s.core.eeprom.fail_writes(True)
    assert s.reply("PARAM_SAVE")["code"] == 7  # eeprom_error
    assert s.reply("PARAM_LOAD")["code"] == 7  # nothing valid stored


def _saved_core(lib: ctypes.CDLL) -> Core:
    core = Core()
    core.param_set(param_id("kd_base"), 1234)
    s = Session(core)
    assert s.reply("PARAM_SAVE").name == "ACK"
    return core


def test_crc_mismatch_gives_defaults(lib: ctypes.CDLL) -> None:
    eeprom = _saved_core(lib).eeprom
    eeprom.poke(10, eeprom.read(10, 1)[0] ^ 0x01)
    s = Session(Core(eeprom=eeprom))
    assert s.core.param_get(param_id("kd_base")) == 1000
    assert s.boot[0]["flags"] & 0x01
    assert s.core.state()["param_source"] == 0


def test_version_mismatch_gives_defaults(lib: ctypes.CDLL) -> None:
    eeprom = _saved_core(lib).eeprom
    eeprom.poke(2, eeprom.read(2, 1)[0] + 1)  # version byte
    assert Session(Core(eeprom=eeprom)).core.param_get(param_id("kd_base")) == 1000


def test_block_validation() -> None:
    core = Core()
    block = core.params_block()
    assert block[:2] == b"FD"[::-1] or block[:2] == bytes([0x46, 0x44])
    assert core.params_load_block(block)
    bad = bytearray(block)
    bad[-1] ^= 0xFF
    assert not core.params_load_block(bytes(bad))
    assert not core.params_load_block(block[:-3])
    assert not core.params_load_block(b"")


def test_unusable_geometry_refused() -> None:
    # each value in range, but 1 count per wheel turn overflows the per-tick arithmetic
    s = Session()
    cpr = param_id("encoder_cpr")
    r = s.reply("PARAM_SET", id=cpr, value=1)
    assert r.name == "NACK" and r["code"] == 4
    assert s.core.param_get(cpr) == 360
    assert s.core.param_set(cpr, 1) == 2


def test_every_core_has_its_own_eeprom() -> None:
    """Two robots of one process: a save through one is not what the other loads; a restart
    of the same robot (its EEPROM handed on) finds its own save."""
    a, b = Session(), Session()
    pid = param_id("kd_base")
    a.reply("PARAM_SET", id=pid, value=1234)
    assert a.reply("PARAM_SAVE").name == "ACK"
    assert b.reply("PARAM_LOAD")["code"] == 7  # eeprom_error: nothing stored in b's EEPROM
    assert b.core.param_get(pid) == 1000
    assert Core(eeprom=a.core.eeprom).param_get(pid) == 1234
    assert Core().param_get(pid) == 1000
    assert a.core.eeprom.read(0, 2) != b.core.eeprom.read(0, 2)  # a's block, b erased
