"""Ground station under load: 50 Hz telemetry to N open pages for a while; lag and memory.

The simulator runs in real time on a pty (``fuzzydrive sim --speed 1``), ``fuzzydrive ui``
serves it, and N WebSocket clients (pages, as the server sees them) read every batch; the first
arms the robot and runs an endless circle so every field moves. For each frame a page gets, the
**lag** is the page's wall clock at receipt minus the server's wall clock when the frame came
off the serial port (both on this machine): how far behind the stream a page is. The server's
**memory** is its resident set size, sampled every few seconds; its growth is the last sample
minus the one after the warm-up, and a least-squares slope over the samples after it.

Run: ``.venv/bin/python bench/bench_ui.py`` (10 minutes, 3 pages; ``--duration 60`` for a
quick look). The last line of stdout is one JSON object.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import aiohttp

ROOT = Path(__file__).resolve().parents[1]
#: Targets of the ground station (docs/ground-station.md).
LAG_LIMIT_MS = 200.0


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def start(cmd: list[str], first_line: bool) -> tuple[subprocess.Popen[str], str]:
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout is not None and p.stderr is not None
    err = p.stderr
    threading.Thread(target=lambda: [None for _ in err], daemon=True).start()
    line = p.stdout.readline().strip() if first_line else ""
    if first_line and not line:
        p.kill()
        raise SystemExit(f"{cmd[3]} printed nothing (exit {p.wait()})")
    return p, line


def stop(p: subprocess.Popen[str]) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


class PageStats:
    def __init__(self) -> None:
        self.frames = 0
        self.telemetry = 0
        self.joined = 0.0
        self.lags: list[float] = []
        self.worst: tuple[float, float] = (0.0, 0.0)  # (lag ms, when: s since the start)
        self.batches = 0
        self.lagging = 0


async def page(url: str, stats: PageStats, until: float, commander: bool, duration: float) -> None:
    async with aiohttp.ClientSession() as s, s.ws_connect(url.replace("http", "ws") + "ws") as ws:
        stats.joined = time.time()
        started = False
        next_id = 1

        async def cmd(op: str, **args: Any) -> None:
            nonlocal next_id
            await ws.send_str(json.dumps({"type": "cmd", "id": next_id, "op": op, "args": args}))
            next_id += 1

        while time.time() < until:
            try:
                m = await ws.receive(timeout=max(0.1, until - time.time()))
            except TimeoutError:
                break
            if m.type != aiohttp.WSMsgType.TEXT:
                raise SystemExit(f"the server closed a page's WebSocket: {m.type}")
            now = time.time()
            d = json.loads(m.data)
            if d["type"] == "frames" and not d.get("history"):  # not the backlog at opening
                stats.batches += 1
                for name, rows in d["frames"].items():
                    if name == "TELEMETRY":
                        stats.telemetry += len(rows)
                    for r in rows:
                        stats.frames += 1
                        lag = (now - r[0]) * 1000.0
                        stats.lags.append(lag)
                        if lag > stats.worst[0]:
                            stats.worst = (lag, now)
            elif d["type"] == "lagging":
                stats.lagging = d["dropped"]
            elif d["type"] == "control" and commander and d["you"] and not started:
                started = True
                await cmd("arm")
                await cmd(
                    "start", kind="circle", speed=0.2, radius=0.5, laps=0, duration=duration + 30
                )
        if commander:
            await cmd("disarm")


def pct(xs: list[float], q: float) -> float:
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))]


def slope_per_min(samples: list[tuple[float, int]]) -> float:
    if len(samples) < 2:
        return 0.0
    n = len(samples)
    mt = sum(t for t, _ in samples) / n
    mv = sum(v for _, v in samples) / n
    num = sum((t - mt) * (v - mv) for t, v in samples)
    den = sum((t - mt) ** 2 for t, _ in samples) or 1.0
    return num / den * 60.0 / 1024.0  # MB per minute


async def run(url: str, pid: int, pages: int, duration: float, sample_s: float) -> dict[str, Any]:
    t0 = time.time()
    load0 = round(os.getloadavg()[0], 2)
    until = t0 + duration
    stats = [PageStats() for _ in range(pages)]
    tasks = [
        asyncio.create_task(page(url, stats[0], until, True, duration)),
    ]
    await asyncio.sleep(0.5)  # the first page takes control
    tasks += [asyncio.create_task(page(url, s, until, False, duration)) for s in stats[1:]]
    samples: list[tuple[float, int]] = []
    while time.time() < until:
        samples.append((time.time() - t0, rss_kb(pid)))
        await asyncio.sleep(min(sample_s, max(0.0, until - time.time())))
    samples.append((time.time() - t0, rss_kb(pid)))
    await asyncio.gather(*tasks)
    warm = min(60.0, duration * 0.2)
    after = [s for s in samples if s[0] >= warm] or samples[-1:]
    lags = [x for s in stats for x in s.lags]
    return {
        "pages": pages,
        "duration_s": round(time.time() - t0, 1),
        "frames_per_page": [s.frames for s in stats],  # TELEMETRY and ground truth
        "telemetry_hz_per_page": [round(s.telemetry / (until - s.joined), 1) for s in stats],
        "lag_ms": {
            "p50": round(pct(lags, 0.5), 1),
            "p99": round(pct(lags, 0.99), 1),
            "max": round(max(lags), 1) if lags else None,
        },
        "lag_limit_ms": LAG_LIMIT_MS,
        "frames_over_limit": sum(x > LAG_LIMIT_MS for x in lags),
        "worst_lag_at_s": [round(s.worst[1] - t0, 1) for s in stats],
        "load_average_1min": [load0, round(os.getloadavg()[0], 2)],
        "lag_ok": bool(lags) and max(lags) <= LAG_LIMIT_MS,
        "dropped_batches": [s.lagging for s in stats],
        "rss_mb": {
            "first": round(samples[0][1] / 1024, 1),
            "after_warmup": round(after[0][1] / 1024, 1),
            "last": round(samples[-1][1] / 1024, 1),
            "max": round(max(v for _, v in samples) / 1024, 1),
        },
        "rss_growth_after_warmup_mb": round((samples[-1][1] - after[0][1]) / 1024, 2),
        "rss_slope_mb_per_min": round(slope_per_min(after), 3),
        "warmup_s": warm,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--duration", type=float, default=600.0, help="seconds (default 600)")
    ap.add_argument("--pages", type=int, default=3, help="open pages (default 3)")
    ap.add_argument("--sample", type=float, default=5.0, help="RSS sample interval [s]")
    a = ap.parse_args()
    fd = [sys.executable, "-m", "fuzzydrive"]
    with tempfile.TemporaryDirectory(prefix="fd-bench-ui-") as tmp:
        link = Path(tmp) / "robot"
        sim, _ = start([*fd, "sim", "--speed", "1", "--link", str(link), "--seed", "1"], True)
        try:
            ui, url = start(
                [*fd, "ui", "--port", str(link), "--listen", "127.0.0.1:0", "--log-dir", tmp],
                True,
            )
            try:
                print(
                    f"bench_ui: {a.pages} pages on {url} for {a.duration:g} s ...",
                    file=sys.stderr,
                    flush=True,
                )
                result = asyncio.run(run(url, ui.pid, a.pages, a.duration, a.sample))
            finally:
                stop(ui)
        finally:
            stop(sim)
    result["cpus"] = os.cpu_count()
    lag, rss = result["lag_ms"], result["rss_mb"]
    print(
        f"lag p50 {lag['p50']} ms, p99 {lag['p99']} ms, max {lag['max']} ms "
        f"(limit {LAG_LIMIT_MS:g}); server RSS {rss['after_warmup']} -> {rss['last']} MB "
        f"after warm-up ({result['rss_slope_mb_per_min']} MB/min); "
        f"TELEMETRY {result['telemetry_hz_per_page']} Hz per page",
        flush=True,
    )
    print(json.dumps(result, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
