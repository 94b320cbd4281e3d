"""`fuzzydrive param`: physical units, refusal before sending, files, EEPROM commands."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fuzzydrive.client.params import (
    ParamError,
    param_file_text,
    read_param_file,
    to_physical,
    to_wire,
)
from fuzzydrive.protocol import SCHEMA, Message
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot


def test_conversions() -> None:
    kp = SCHEMA.param("kp_base")
    assert to_wire(kp, "2.5") == 2500 and to_physical(kp, 2500) == 2.5
    mode = SCHEMA.param("controller_mode")
    assert to_wire(mode, "pid") == 0 and to_physical(mode, 2) == "hybrid"
    with pytest.raises(ParamError, match=r"out of range: allowed 0.000..30.000 rad/s"):
        to_wire(kp, 30.0006)
    with pytest.raises(ParamError, match=r"not one of pid\|flc\|hybrid"):
        to_wire(mode, "fuzzy")
    with pytest.raises(ParamError, match="not a number"):
        to_wire(kp, "fast")


def test_param_file_roundtrip_and_errors(tmp_path: Path) -> None:
    values = {p.name: p.default for p in SCHEMA.params}
    values["kp_base"] = 2345
    f = tmp_path / "p.toml"
    f.write_text(param_file_text(values))
    assert read_param_file(f) == values
    bad = tmp_path / "bad.toml"
    bad.write_text('kp_base = 99\nnope = 1\ncontroller_mode = "fuzzy"\n')
    with pytest.raises(ParamError) as info:
        read_param_file(bad)
    msg = str(info.value)
    assert "kp_base = 99" in msg and "unknown parameter 'nope'" in msg and "fuzzy" in msg


@pytest.mark.slow
def test_param_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sent: list[Message] = []
    with SimBot(link=tmp_path / "robot", on_frame=sent.append) as bot:
        port = ["--port", str(bot.link)]
        assert run_cli(["param", "list", *port, "--json"]) == 0
        rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert [r["name"] for r in rows] == [p.name for p in SCHEMA.params]
        kp = next(r for r in rows if r["name"] == "kp_base")
        assert kp["value"] == 2.0 and kp["unit"] == "rad/s" and kp["max"] == 30.0

        # out of range: refused with the reason, nothing sent
        n_before = len(sent)
        assert run_cli(["param", "set", "kp_base", "31", *port]) == 2
        err = capsys.readouterr().err
        assert "out of range" in err and "0.000..30.000 rad/s" in err
        assert len(sent) == n_before  # the port was not even opened

        assert run_cli(["param", "set", "kp_base", "2.5", "controller_mode", "pid", *port]) == 0
        assert "kp_base = 2.500 rad/s" in capsys.readouterr().out
        assert run_cli(["param", "get", "kp_base", *port]) == 0
        assert "2.500" in capsys.readouterr().out

        dump = tmp_path / "robot.toml"
        assert run_cli(["param", "dump", *port, "-o", str(dump)]) == 0
        assert read_param_file(dump)["kp_base"] == 2500
        assert run_cli(["param", "reset", *port]) == 0
        assert run_cli(["param", "get", "kp_base", *port, "--json"]) == 0
        assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])[0]["value"] == 2.0
        assert run_cli(["param", "apply", str(dump), *port]) == 0
        assert run_cli(["param", "get", "kp_base", "controller_mode", *port]) == 0
        out = capsys.readouterr().out
        assert "kp_base = 2.500" in out and "controller_mode = pid" in out
        assert run_cli(["param", "save", *port]) == 0
        assert run_cli(["param", "load", *port]) == 0
        assert run_cli(["param", "get", "nothing", *port]) == 2
        assert "unknown parameter" in capsys.readouterr().err
    names = {m.name for m in sent}
    assert {"PARAM_SET", "PARAM_GET", "PARAM_SAVE", "PARAM_LOAD", "PARAM_RESET"} <= names


def test_firmware_nack_out_of_range_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # a host whose idea of the range is wider than the robot's: the NACK is reported
    import fuzzydrive.tools.param as param_tool

    monkeypatch.setattr(param_tool, "to_wire", lambda p, v, **_: 99_999)
    with SimBot(link=tmp_path / "robot") as bot:
        assert run_cli(["param", "set", "kp_base", "99.999", "--port", str(bot.link)]) == 2
    err = capsys.readouterr().err
    assert "refused by the robot: out_of_range" in err


def test_every_unit_is_shown_in_si() -> None:
    from fuzzydrive.client.params import KEPT_UNITS, SI_UNITS, host_unit

    for p in SCHEMA.params:
        assert p.unit in SI_UNITS or p.unit in KEPT_UNITS, f"{p.name}: no SI unit for {p.unit!r}"
        assert host_unit(p) in KEPT_UNITS or host_unit(p) in {u for u, _ in SI_UNITS.values()}
    assert host_unit(SCHEMA.param("omega_max")) == "rad/s"
    assert host_unit(SCHEMA.param("wheel_diameter")) == "m"
    assert host_unit(SCHEMA.param("wheel_corr_left")) == ""  # a ratio
    assert to_physical(SCHEMA.param("wheel_diameter"), 85_000) == 0.085
    assert to_wire(SCHEMA.param("omega_max"), "3.5") == 3500
    assert to_wire(SCHEMA.param("host_timeout"), 1.0) == 1000  # s -> ms
    assert to_physical(SCHEMA.param("wheel_corr_right"), 1_002_500) == 1.0025


def test_rounding_is_reported() -> None:
    notes: list[str] = []
    assert to_wire(SCHEMA.param("ki_base"), "0.0035", notes=notes) == 4
    assert notes == [
        "ki_base: stored 0.004 rad/s^2 for 0.0035 rad/s^2: the nearest representable value "
        "(resolution 0.001 rad/s^2)"
    ]
    notes.clear()
    assert to_wire(SCHEMA.param("v_max"), "0.3", notes=notes) == 300
    assert notes == []  # 0.3 / 0.001 in floating point is not 300 exactly, but it is stored so
