"""Regenerate the ground station's screenshots in docs/images (headless Chromium, simulator).

Run: ``.venv/bin/python tools/ui_screenshots.py`` (about a minute). Needs Debian's chromium and
chromium-driver. The simulator runs at 2x real time on a pty; the page runs the paper's
initial-error circle (0.22 m to the right of the path) and a refused parameter edit.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images"
FD = [sys.executable, "-m", "fuzzydrive"]
FLAGS = (
    "--headless=new --no-sandbox --disable-gpu --disable-background-networking "
    "--disable-component-update --disable-sync --no-first-run --disable-dev-shm-usage "
    "--window-size=1400,1250 --hide-scrollbars"
).split()


def until(d: Any, script: str, timeout: float = 60.0) -> Any:
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(d, timeout, 0.05).until(lambda x: x.execute_script(f"return {script};"))


def main() -> int:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        link = Path(tmp) / "robot"
        sim = subprocess.Popen(
            [*FD, "sim", "--speed", "2", "--link", str(link), "--seed", "3"],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert sim.stdout is not None
        sim.stdout.readline()
        ui = subprocess.Popen(
            [*FD, "ui", "--port", str(link), "--listen", "127.0.0.1:0", "--log-dir", tmp],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert ui.stdout is not None
        url = ui.stdout.readline().strip()
        opts = webdriver.ChromeOptions()
        opts.binary_location = "/usr/bin/chromium"
        for a in [*FLAGS, f"--user-data-dir={tmp}/profile"]:
            opts.add_argument(a)
        d = webdriver.Chrome(options=opts, service=Service("/usr/bin/chromedriver"))
        try:
            d.get(url)
            until(d, "window.fd && fd.table && fd.control && fd.frames > 0 && fd.params.length")
            d.execute_script("document.getElementById('window').value = '30';")
            form = d.find_element("id", "trajform")
            for name, value in (("speed", "0.3"), ("offset_y", "-0.22"), ("laps", "2")):
                box = form.find_element("name", name)
                box.clear()
                box.send_keys(value)
            d.find_element("id", "arm").click()
            until(d, "fd.state === 'armed'")
            d.find_element("id", "start").click()
            until(d, "document.getElementById('traj').textContent === 'circle: running'")
            t0 = time.monotonic()
            until(d, "fd.store.TELEMETRY.t.length > 0")
            # one and a half laps of robot time (2x real time): about 8 s of wall time
            until(d, f"performance.now() > {d.execute_script('return performance.now();')} + 8000")
            d.find_element("id", "rec_start").click()
            until(d, "document.getElementById('rec_state').textContent.startsWith('recording')")
            d.save_screenshot(str(OUT / "ground-station.png"))
            # parameters: an accepted and a refused edit
            for name, value in (("kp_base", "2.5\n"), ("omega_max", "9000\n")):
                box = d.find_element("css selector", f"#params tr[data-name='{name}'] input")
                box.clear()
                box.send_keys(value)
                until(d, f"document.querySelector(\"#params tr[data-name='{name}'] .res\")"
                      ".textContent !== 'sending…'")
            d.execute_script("document.getElementById('rec_stop').click();")
            # a second page: read-only
            d.switch_to.new_window("tab")
            d.get(url)
            until(d, "window.fd && fd.control && fd.params.length && fd.frames > 0")
            until(d, "document.getElementById('control').textContent.includes('another page')")
            d.execute_script(
                "document.querySelector('#params tr[data-name=\"omega_max\"]').scrollIntoView("
                "{block: 'center'});"
            )
            first = d.window_handles[0]
            d.switch_to.window(first)
            d.execute_script(
                "document.querySelector('#params tr[data-name=\"omega_max\"]').scrollIntoView("
                "{block: 'center'});"
            )
            d.save_screenshot(str(OUT / "ground-station-params.png"))
            d.switch_to.window(d.window_handles[1])
            d.execute_script("window.scrollTo(0, 0);")
            d.save_screenshot(str(OUT / "ground-station-readonly.png"))
            print(f"screenshots in {OUT} ({time.monotonic() - t0:.0f} s)")
        finally:
            d.quit()
            for p in (ui, sim):
                p.send_signal(signal.SIGTERM)
                p.wait(15)
    return 0


if __name__ == "__main__":
    sys.exit(main())
