"""The ground station without a browser: the field table, the command line, the WebSocket's
rules (origin, read-only pages), the trajectory and parameter entries."""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
from typing import Any

import pytest

from fuzzydrive.cli import CliError
from fuzzydrive.client.params import lookup
from fuzzydrive.protocol import DEFAULT, SCHEMA
from fuzzydrive.ui import fields
from fuzzydrive.ui.bridge import UiError, param_wire, trajectory_fields
from fuzzydrive.ui.cli import parse_listen
from tests.ui.conftest import Station, fuzzydrive

pytestmark = pytest.mark.slow  # a station and WebSocket clients per test, seconds each


def test_field_table_names_only_fields_of_the_definition() -> None:
    assert fields.check() == []
    for p in fields.PLOTS:
        assert {s.message for s in p.series} == {p.message}, p.id
    t = fields.page_table()
    assert set(t["messages"]) == set(fields.streamed_messages())
    assert "state" in t["messages"]["TELEMETRY"]["enums"]


def test_field_table_check_names_a_missing_field(monkeypatch: pytest.MonkeyPatch) -> None:
    bad = (fields.Plot("x", "x", "", (fields.Series("no_such_field", "?"),)),)
    monkeypatch.setattr(fields, "PLOTS", fields.PLOTS + bad)
    assert fields.check() == ["TELEMETRY.no_such_field: no such field"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("127.0.0.1:8050", ("127.0.0.1", 8050)),
        ("localhost:0", ("127.0.0.1", 0)),
        ("0.0.0.0:9000", ("0.0.0.0", 9000)),
        ("[::1]:8050", ("::1", 8050)),
    ],
)
def test_parse_listen(text: str, expected: tuple[str, int]) -> None:
    assert parse_listen(text) == expected


@pytest.mark.parametrize("text", ["8050", "127.0.0.1", "127.0.0.1:x", "1.2.3.4:70000", "host:1"])
def test_parse_listen_refuses(text: str) -> None:
    with pytest.raises(CliError):
        parse_listen(text)


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        fuzzydrive(*args), capture_output=True, text=True, timeout=60, check=False
    )


def test_bad_listen_is_a_one_line_error() -> None:
    out = _run("ui", "--port", "sim://?seed=1", "--listen", "nowhere")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "fuzzydrive: error: --listen 'nowhere': expected HOST:PORT, e.g. 127.0.0.1:8050"
    ]


def test_missing_port_is_a_one_line_error(tmp_path: Any) -> None:
    out = _run("ui", "--port", str(tmp_path / "nothing"), "--listen", "127.0.0.1:0")
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("fuzzydrive: error: ")
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_address_in_use_is_a_one_line_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        out = _run("ui", "--port", "sim://?seed=1", "--listen", f"127.0.0.1:{port}")
    assert out.returncode == 2
    assert "cannot listen on 127.0.0.1:" in out.stderr and "Traceback" not in out.stderr


def test_trajectory_entries_in_si_units() -> None:
    f = trajectory_fields({"kind": "circle", "speed": "0.3", "radius": "0.4", "laps": "2"})
    assert (f["speed_mm_s"], f["radius_mm"], f["laps"], f["direction"]) == (300, 400, 2, 1)
    f = trajectory_fields({"kind": "line", "length": "2", "offset_heading": "90"})
    assert (f["length_mm"], f["radius_mm"], f["offset_heading_mrad"]) == (2000, 0, 1571)
    with pytest.raises(UiError, match=r"speed is out of range: allowed -2..2 m/s"):
        trajectory_fields({"kind": "circle", "speed": "5"})
    with pytest.raises(UiError, match="not a number"):
        trajectory_fields({"kind": "circle", "radius": "big"})
    with pytest.raises(UiError, match="one of line, circle, eight, square"):
        trajectory_fields({"kind": "spiral"})


def test_parameter_entries_are_sent_as_typed_even_out_of_range() -> None:
    kp = lookup("kp_base")
    assert param_wire(kp, "2.5") == 2500
    assert param_wire(kp, "31") == 31000  # the robot refuses it, with its reason
    assert param_wire(lookup("controller_mode"), "pid") == 0
    with pytest.raises(UiError, match="not a number"):
        param_wire(kp, "fast")
    with pytest.raises(UiError, match="32-bit"):
        param_wire(kp, "1e12")
    assert len(SCHEMA.params) > 0


async def _ws_session(url: str, origin: str | None) -> int:
    import aiohttp

    headers = {"Origin": origin} if origin else {}
    async with aiohttp.ClientSession() as s:
        try:
            async with s.ws_connect(url.replace("http", "ws") + "ws", headers=headers) as ws:
                await ws.close()
                return 101
        except aiohttp.WSServerHandshakeError as exc:
            return exc.status


def test_websocket_from_another_origin_is_refused(station: Station) -> None:
    assert asyncio.run(_ws_session(station.url, "http://evil.example")) == 403
    assert asyncio.run(_ws_session(station.url, station.url.rstrip("/"))) == 101


async def _two_pages(url: str) -> tuple[dict[str, Any], dict[str, Any]]:
    import aiohttp

    async def until(ws: Any, kind: str, **match: Any) -> dict[str, Any]:
        async for m in ws:
            d = json.loads(m.data)
            if d["type"] == kind and all(d.get(k) == v for k, v in match.items()):
                return dict(d)
        raise AssertionError(f"no {kind}")

    ws_url = url.replace("http", "ws") + "ws"
    async with aiohttp.ClientSession() as s, s.ws_connect(ws_url) as a:
        await until(a, "control", you=True)
        async with s.ws_connect(ws_url) as b:
            await until(b, "control", you=False, taken=True)
            await b.send_str(json.dumps({"type": "cmd", "id": 1, "op": "param_reset"}))
            refused = await until(b, "reply", id=1)
            await b.send_str(json.dumps({"type": "cmd", "id": 2, "op": "take"}))
            taken = await until(b, "reply", id=2)
            return refused, taken


def test_read_only_page_is_refused_by_the_server(station: Station) -> None:
    refused, taken = asyncio.run(_two_pages(station.url))
    assert not refused["ok"] and "read-only" in refused["error"]
    assert not taken["ok"] and taken["error"] == "another page has control"


async def _square(url: str, done: Any) -> None:
    """Arm and start a 0.4 m square from the page's side of the WebSocket, and keep the page
    open until ``done()`` (a closed page disarms the robot after the grace period)."""
    import aiohttp

    ws_url = url.replace("http", "ws") + "ws"
    async with aiohttp.ClientSession() as s, s.ws_connect(ws_url) as ws:
        cmds = (
            ("arm", {}),
            ("start", {"kind": "square", "length": "0.4", "speed": "0.2", "direction": "ccw"}),
        )
        for n, (op, args) in enumerate(cmds):
            await ws.send_str(json.dumps({"type": "cmd", "id": n, "op": op, "args": args}))
        async for m in ws:
            d = json.loads(m.data)
            if d["type"] == "reply":
                assert d["ok"], d
            if done():
                return


def test_square_is_four_sides_from_its_corners(tmp_path: Any) -> None:
    """The page's square is the firmware's (turns in place at the corners)."""
    from tests.tools.simbot import SimBot
    from tests.ui.conftest import start_station

    states = DEFAULT.enums["TrajectoryState"]
    with SimBot(link=tmp_path / "robot", speed=4.0) as bot:
        st = start_station(str(bot.link), tmp_path / "logs")
        try:

            def done() -> bool:
                tel = [m for m in bot.sent if m.name == "TELEMETRY"]
                ran = any(m["traj_state"] == states["RUNNING"] for m in tel)
                return ran and tel[-1]["traj_state"] == states["DONE"]

            asyncio.run(asyncio.wait_for(_square(st.url, done), 60))
        finally:
            st.stop()
        tel = [m for m in bot.sent if m.name == "TELEMETRY"]
    xs = [m["x_mm"] / 1000 for m in tel]
    ys = [m["y_mm"] / 1000 for m in tel]
    # the robot booted at the origin heading +x; ccw: (0,0) (0.4,0) (0.4,0.4) (0,0.4) (0,0)
    assert max(xs) == pytest.approx(0.4, abs=0.03)
    assert max(ys) == pytest.approx(0.4, abs=0.03)
    assert min(xs) > -0.03 and min(ys) > -0.03
    assert abs(xs[-1]) < 0.03 and abs(ys[-1]) < 0.03, (xs[-1], ys[-1])
