"""The ground station in a real headless Chromium, against the simulator on a real pty."""

from __future__ import annotations

import itertools
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive.tools.logfile import read_log
from tests.tools.simbot import SimBot
from tests.ui.conftest import TIMEOUT, Robot, Station, fuzzydrive, start_station
from tests.waiting import rows_in

pytestmark = pytest.mark.slow  # a real headless Chromium per test

STATE = DEFAULT.enums["SafetyState"]


def wait(d: Any, script: str, what: str, timeout: float = TIMEOUT) -> Any:
    """Wait until the page's ``script`` (an expression) is truthy; its value."""
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        return WebDriverWait(d, timeout, poll_frequency=0.05).until(
            lambda drv: drv.execute_script(f"return {script};")
        )
    except TimeoutException:
        raise AssertionError(f"timed out waiting for {what} ({script})") from None


def until(cond: Any, what: str, timeout: float = TIMEOUT) -> Any:
    """Wait until ``cond()`` (Python side) is truthy; its value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def open_page(d: Any, url: str) -> None:
    d.get(url)
    wait(
        d,
        "window.fd && fd.table && fd.control && fd.frames > 0 && fd.params.length > 0",
        "the page",
    )


def text(d: Any, element_id: str) -> str:
    return str(d.execute_script(f"return document.getElementById('{element_id}').textContent;"))


def click(d: Any, element_id: str) -> None:
    el = d.find_element("id", element_id)
    # centred: the sticky top bar must not cover it
    d.execute_script("arguments[0].scrollIntoView({block: 'center'});", el)
    el.click()


def canvas_hash(d: Any, selector: str) -> str:
    return str(d.execute_script(f"return document.querySelector('{selector}').toDataURL();"))


def blue_pixels(d: Any) -> int:
    """Pixels of the odometry colour on the x-y canvas: the drawn path."""
    return int(
        d.execute_script(
            """
            const c = document.getElementById('path'), g = c.getContext('2d');
            const px = g.getImageData(0, 0, c.width, c.height).data; let n = 0;
            for (let i = 0; i < px.length; i += 4)
              if (Math.abs(px[i] - 37) < 40 && Math.abs(px[i+1] - 99) < 40 && px[i+2] > 190) n++;
            return n;"""
        )
    )


def severe_console(d: Any) -> list[str]:
    return [e["message"] for e in d.get_log("browser") if e["level"] == "SEVERE"]


def last_state(robot: Robot) -> int:
    return int(robot.telemetry()[-1]["state"])


def test_page_loads_and_plots_update(station: Station, browser: Any) -> None:
    open_page(browser, station.url)
    wait(browser, "document.getElementById('link').textContent.includes('connected')", "link")
    assert text(browser, "state") == "disarmed"
    assert "you have control" in text(browser, "control")
    wait(browser, "fd.renders > 0", "a first render")
    # every panel of the field table is on the page, as a uPlot
    plots = browser.execute_script("return fd.table.plots.map(p => p.id);")
    for pid in plots:
        assert browser.find_elements("css selector", f"#plot-{pid} canvas"), pid
    first = canvas_hash(browser, f"#plot-{plots[0]} canvas")
    n0 = browser.execute_script("return fd.frames;")
    wait(browser, f"fd.frames > {n0} + 25", "more frames")
    wait(
        browser,
        f"document.querySelector('#plot-{plots[0]} canvas').toDataURL() !== {first!r}",
        "the rendered series to change",
    )
    # the page keeps every frame of the 50 Hz stream: consecutive ticks, none missing
    f0 = browser.execute_script("return fd.store.TELEMETRY.t.length;")
    wait(browser, f"fd.store.TELEMETRY.t.length >= {f0} + 50", "50 more telemetry frames")
    i = browser.execute_script("return fd.table.messages.TELEMETRY.fields.indexOf('t_ms');")
    t_ms = browser.execute_script(f"return fd.store.TELEMETRY.cols[{i}].slice(-50);")
    steps = [b - a for a, b in itertools.pairwise(t_ms)]
    lost = browser.execute_script("return fd.link.host.lost_frames;")
    # (frames the link lost, e.g. the simulator's pty backing up on a loaded machine, are not
    # the page's: then only the order is checked)
    assert steps == [20] * 49 if lost == 0 else all(d > 0 and d % 20 == 0 for d in steps)
    assert severe_console(browser) == []


def test_arm_circle_path_then_estop_within_one_tick(
    robot: Robot, station: Station, browser: Any
) -> None:
    estop_at: list[int] = []
    robot.on_receive.append(
        lambda m: estop_at.append(robot.bot.robot.ticks) if m.name == "ESTOP" else None
    )
    open_page(browser, station.url)
    click(browser, "arm")
    wait(browser, "fd.state === 'armed'", "armed")
    assert last_state(robot) == STATE.ARMED
    before = blue_pixels(browser)
    click(browser, "start")  # the form's defaults: a circle of 0.5 m at 0.2 m/s
    wait(browser, "document.getElementById('traj').textContent === 'circle: running'", "circle")
    until(lambda: blue_pixels(browser) > before + 300, "the path to be drawn")
    wait(browser, "fd.pathPoints > 100", "the path's points")
    until(lambda: abs(robot.bot.core_state()["pwm_l"]) > 0, "the motors to run")
    from selenium.webdriver.common.keys import Keys

    browser.find_element("tag name", "body").send_keys(Keys.ESCAPE)  # the e-stop shortcut
    wait(browser, "fd.state === 'estop'", "the page to show the e-stop")
    assert estop_at, "the robot received no ESTOP"
    period = robot.bot.robot.period_ms
    tick_ms = estop_at[0] * period  # t_ms of the first tick that ran after ESTOP arrived
    tel = until(
        lambda: [m for m in robot.telemetry() if m["t_ms"] >= tick_ms], "telemetry after it"
    )
    before_estop = [m for m in robot.telemetry() if m["t_ms"] < tick_ms][-1]
    assert before_estop["state"] == STATE.ARMED
    first = tel[0]
    assert first["t_ms"] == tick_ms, "the robot's clock is not ticks x period"
    assert first["state"] == STATE.ESTOP
    # the diagnostic frame of that tick (sent just before its TELEMETRY, at once on a change of
    # state) has the PWM the tick wrote
    sent = robot.bot.sent
    k = next(i for i, m in enumerate(sent) if m.name == "TELEMETRY" and m["t_ms"] == tick_ms)
    diag = next(m for m in reversed(sent[:k]) if m.name == "TELEMETRY_DIAG")
    assert diag["pwm_l"] == 0 and diag["pwm_r"] == 0
    # the e-stop holds: Arm is refused until the fault is cleared
    click(browser, "arm")
    wait(browser, "document.getElementById('notices').textContent.includes('bad_state')", "NACK")
    click(browser, "clear_fault")
    wait(browser, "fd.state === 'disarmed'", "cleared")


def test_parameter_edit_reaches_robot_and_refusal_shows_reason(
    robot: Robot, station: Station, browser: Any
) -> None:
    open_page(browser, station.url)
    row = "#params tr[data-name='kp_base']"
    box = browser.find_element("css selector", f"{row} input")
    box.clear()
    box.send_keys("2.5\n")
    wait(browser, f"document.querySelector(\"{row} .res\").textContent === '✓ 2.5'", "ACK")
    sets = [m for m in robot.received if m.name == "PARAM_SET"]
    assert (sets[-1]["id"], sets[-1]["value"]) == (1, 2500)
    box.clear()  # WebDriver's clear blurs the box; a refresh now must not undo the edit
    browser.execute_script("renderParams(fd.params);")
    box.send_keys("31\n")
    reason = wait(
        browser,
        f'document.querySelector("{row} .res.refused")?.textContent',
        "the refusal",
    )
    assert "out_of_range" in reason and "0.000..30.000" in reason, reason
    sets = [m for m in robot.received if m.name == "PARAM_SET"]
    assert (sets[-1]["id"], sets[-1]["value"]) == (1, 31000), "the robot judged it, not the page"
    # EEPROM: save 2.5, reset to the default 2.0, load 2.5 back
    click(browser, "param_save")
    wait(
        browser, "document.getElementById('notices').textContent.includes('param save: ok')", "save"
    )
    click(browser, "param_reset")
    wait(browser, "fd.params.find(p => p.name === 'kp_base').value === 2", "the default")
    click(browser, "param_load")
    wait(browser, "fd.params.find(p => p.name === 'kp_base').value === 2.5", "EEPROM value")
    # an enumeration is a drop-down
    assert browser.find_elements("css selector", "#params tr[data-name='controller_mode'] select")
    # modes: SET_MODE reaches the robot and its telemetry shows them
    browser.execute_script(
        "document.getElementById('controller').value = 'pid';"
        "document.getElementById('inner').value = 'motor_flc';"
    )
    click(browser, "set_mode")
    wait(browser, "document.getElementById('mode').textContent === 'pid / motor_flc'", "mode")
    modes = [m for m in robot.received if m.name == "SET_MODE"]
    assert (modes[-1]["controller"], modes[-1]["inner"]) == (0, 1)


def test_recording_downloads_a_log_that_plot_reads(
    station: Station, browser: Any, tmp_path: Path
) -> None:
    open_page(browser, station.url)
    click(browser, "rec_start")
    wait(browser, "document.getElementById('rec_state').textContent.startsWith('recording')", "rec")
    n = browser.execute_script("return fd.store.TELEMETRY.t.length;")
    wait(browser, f"fd.store.TELEMETRY.t.length > {n} + 60", "rows to record")
    click(browser, "rec_stop")
    wait(browser, "document.getElementById('rec_state').textContent === 'not recording'", "stop")
    href = wait(browser, "document.querySelector('#logs a')?.href", "the download link")
    with urllib.request.urlopen(href, timeout=10) as resp:
        assert "attachment" in resp.headers["Content-Disposition"]
        data = resp.read()
    path = tmp_path / "downloaded.csv"
    path.write_bytes(data)
    cols, meta = read_log(path)
    assert len(cols["t_ms"]) >= 50
    assert meta.end is not None and meta.has_ground_truth
    out = subprocess.run(
        fuzzydrive("plot", str(path), "-o", str(tmp_path / "fig.png")),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "fig.png").stat().st_size > 10_000
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(station.url + "logs/..%2Fsecret.csv", timeout=10)
    assert e.value.code == 404


def test_second_page_is_read_only_until_the_first_releases(
    robot: Robot, station: Station, browser: Any
) -> None:
    open_page(browser, station.url)
    first = browser.current_window_handle
    # more than a second of frames in the station's history before the second page opens
    wait(browser, "fd.store.TELEMETRY.t[0] < Date.now() / 1000 - 1.0", "a second of frames")
    browser.switch_to.new_window("tab")
    open_page(browser, station.url)
    second = browser.current_window_handle
    # a page that opens gets the recent frames: its curves do not start empty
    assert browser.execute_script("return fd.store.TELEMETRY.t[0] < Date.now() / 1000 - 0.5;")
    wait(browser, "document.getElementById('control').textContent.includes('another page')", "ro")
    assert not browser.find_element("id", "arm").is_enabled()
    assert not browser.find_element("css selector", "#params tbody input").is_enabled()
    assert browser.find_element("id", "estop").is_enabled()
    # the server refuses it too, whatever the page shows
    reply = browser.execute_async_script("const done = arguments[0]; command('arm').then(done);")
    assert not reply["ok"] and "read-only" in reply["error"]
    assert last_state(robot) == STATE.DISARMED
    browser.switch_to.window(first)
    click(browser, "release")
    browser.switch_to.window(second)
    wait(browser, "document.getElementById('control').textContent.includes('free')", "free")
    click(browser, "take")
    wait(browser, "fd.control.you === true", "control")
    click(browser, "arm")
    wait(browser, "fd.state === 'armed'", "armed by the second page")
    browser.switch_to.window(first)
    wait(browser, "fd.control.you === false && fd.control.taken", "the first is read-only now")
    click(browser, "estop")  # any page may e-stop
    wait(browser, "fd.state === 'estop'", "e-stop from the read-only page")


def test_closing_the_commanding_page_disarms_after_the_grace(
    robot: Robot, station: Station, browser: Any
) -> None:
    open_page(browser, station.url)
    assert "2 s disarms the robot" in text(browser, "grace")
    click(browser, "arm")
    wait(browser, "fd.state === 'armed'", "armed")
    commander = browser.current_window_handle
    browser.switch_to.new_window("tab")
    open_page(browser, station.url)
    observer = browser.current_window_handle
    browser.switch_to.window(commander)
    closed = time.monotonic()
    browser.close()
    browser.switch_to.window(observer)
    until(lambda: last_state(robot) == STATE.DISARMED, "the robot to be disarmed", timeout=10)
    assert time.monotonic() - closed >= 1.9, "disarmed before the grace period was over"
    wait(browser, "fd.state === 'disarmed'", "the page to show it")
    wait(browser, "document.getElementById('notices').textContent.includes('disarmed')", "notice")
    wait(browser, "fd.control.taken === false", "control free")


def test_reloading_the_commanding_page_keeps_control_and_the_robot_armed(
    robot: Robot, browser: Any, tmp_path: Path
) -> None:
    # a 4 s grace: a reload on a loaded machine must come back within it
    station = start_station(str(robot.bot.link), tmp_path / "logs", "--grace", "4")
    try:
        open_page(browser, station.url)
        assert "more than 4 s disarms" in text(browser, "grace")
        click(browser, "arm")
        wait(browser, "fd.state === 'armed'", "armed")
        browser.refresh()
        open_page(browser, station.url)
        assert browser.execute_script("return fd.control.you;")
        # past the grace period: still armed (the same page came back in time)
        t = robot.telemetry()[-1]["t_ms"]
        until(lambda: robot.telemetry()[-1]["t_ms"] > t + 4500, "4.5 s of robot time")
        assert last_state(robot) == STATE.ARMED
        click(browser, "disarm")
        wait(browser, "fd.state === 'disarmed'", "disarmed")
        browser.get("about:blank")
    finally:
        assert station.stop() in (0, 143)


def test_lost_robot_port_shows_and_comes_back(robot: Robot, station: Station, browser: Any) -> None:
    open_page(browser, station.url)
    click(browser, "rec_start")
    wait(browser, "document.getElementById('rec_state').textContent.startsWith('recording')", "rec")
    # rows on disk before the port goes, or the first segment may be empty
    until(lambda: any(rows_in(p) > 5 for p in station.log_dir.glob("*.csv")), "recorded rows")
    link = robot.bot.link
    robot.bot.stop()
    wait(browser, "document.getElementById('link').textContent === 'robot: port lost'", "lost")
    wait(browser, "!document.getElementById('banner').hidden", "the banner")
    reply = browser.execute_async_script("const done = arguments[0]; command('arm').then(done);")
    assert not reply["ok"] and "port is lost" in reply["error"], reply
    with SimBot(link=link, speed=1.0):
        wait(
            browser,
            "document.getElementById('link').textContent.startsWith('robot: connected')",
            "back",
        )
        n = browser.execute_script("return fd.frames;")
        wait(browser, f"fd.frames > {n} + 20", "telemetry again")
        wait(browser, "document.getElementById('banner').hidden", "the banner gone")
        click(browser, "rec_stop")
        wait(
            browser, "document.getElementById('rec_state').textContent === 'not recording'", "stop"
        )
    # the recording has the outage as a gap row and a new segment, as `fuzzydrive log` writes it
    (log,) = station.log_dir.glob("*.csv")
    cols, meta = read_log(log)
    assert len(meta.gaps) == 1 and "port_lost" in meta.gaps[0].reason, meta.gaps
    assert set(cols["segment"]) == {0.0, 1.0}
    assert meta.end is not None
