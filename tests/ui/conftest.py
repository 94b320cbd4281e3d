"""Fixtures of the ground-station tests: the simulator on a real pty, `fuzzydrive ui` as a
process, and Debian's headless Chromium driven by Selenium through chromium-driver.

Nothing here waits a fixed time: every wait is on a condition (a DOM state, a line printed,
a frame the robot sent), with a timeout that only a failure reaches.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from fuzzydrive.protocol import Message
from tests.tools.simbot import SimBot

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
#: Chromium as root in a container: no sandbox, no GPU, nothing fetched, a fresh profile.
CHROME_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
    "--window-size=1400,1200",
)
#: Generous: only a failing test waits this long.
TIMEOUT = 20.0


@dataclass
class Robot:
    """The simulated robot and what it received from the host (frames, in order)."""

    bot: SimBot
    received: list[Message] = field(default_factory=list)
    on_receive: list[Callable[[Message], None]] = field(default_factory=list)

    def _frame(self, m: Message) -> None:
        self.received.append(m)
        for f in self.on_receive:
            f(m)

    def telemetry(self) -> list[Message]:
        return [m for m in self.bot.sent if m.name == "TELEMETRY"]


@pytest.fixture
def robot(tmp_path: Path) -> Iterator[Robot]:
    r = Robot(SimBot(link=tmp_path / "robot", speed=1.0))
    r.bot.on_frame = r._frame
    with r.bot:
        yield r


@dataclass
class Station:
    """A running ``fuzzydrive ui`` process."""

    proc: subprocess.Popen[str]
    url: str
    log_dir: Path
    stderr: list[str]

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode


def fuzzydrive(*args: str) -> list[str]:
    return [sys.executable, "-m", "fuzzydrive", *args]


def start_station(port: str, log_dir: Path, *extra: str) -> Station:
    """Start ``fuzzydrive ui`` on a free loopback port; returns once it printed its URL."""
    proc = subprocess.Popen(
        fuzzydrive(
            "ui", "--port", port, "--listen", "127.0.0.1:0", "--log-dir", str(log_dir), *extra
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stderr is not None
    stderr: list[str] = []
    err = proc.stderr

    def drain() -> None:
        for line in err:
            stderr.append(line)

    threading.Thread(target=drain, daemon=True).start()
    got: list[str] = []
    out = proc.stdout
    reader = threading.Thread(target=lambda: got.append(out.readline()), daemon=True)
    reader.start()
    reader.join(TIMEOUT)
    if not got or not got[0].startswith("http://"):
        proc.kill()
        proc.wait(5)
        raise AssertionError(f"fuzzydrive ui printed no URL: {got} {''.join(stderr)}")
    return Station(proc, got[0].strip(), log_dir, stderr)


@pytest.fixture
def station(robot: Robot, tmp_path: Path) -> Iterator[Station]:
    s = start_station(str(robot.bot.link), tmp_path / "logs")
    try:
        yield s
    finally:
        rc = s.stop()
        assert rc in (0, 128 + signal.SIGTERM), "".join(s.stderr)
        assert "Traceback" not in "".join(s.stderr), "".join(s.stderr)


def _driver() -> Any:
    if not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)):
        pytest.skip(
            "Debian's chromium and chromium-driver are not installed "
            "(tools/bootstrap.sh installs them as root)"
        )
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    os.environ["SE_OFFLINE"] = "true"  # Selenium Manager must not look for a browser to fetch
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in CHROME_FLAGS:
        opts.add_argument(a)
    profile = tempfile.mkdtemp(prefix="fd-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    d._fd_profile = profile
    return d


@pytest.fixture(scope="module")
def chrome() -> Iterator[Any]:
    """One headless Chromium per test module (a tab per page)."""
    d = _driver()
    try:
        yield d
    finally:
        d.quit()
        shutil.rmtree(d._fd_profile, ignore_errors=True)


@pytest.fixture
def browser(chrome: Any) -> Iterator[Any]:
    """The module's browser, left with one blank tab after each test (its pages closed)."""
    yield chrome
    handles = chrome.window_handles
    for h in handles[1:]:
        chrome.switch_to.window(h)
        chrome.close()
    chrome.switch_to.window(handles[0])
    chrome.get("about:blank")
