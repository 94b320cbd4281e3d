"""The web side of the ground station: an aiohttp server, one WebSocket per page.

Every 40 ms (25 Hz, screen rate) the frames the link thread received are sent to every page as
one JSON batch. Each page has its own bounded send queue: a page that cannot keep up loses its
oldest batches (counted, shown in the page), and never slows the others or the robot link.

Control: one page commands at a time (the first to connect, or the one that takes control once
it is free); the others are read-only, except for the e-stop, which every page may send. When
the commanding page closes or its WebSocket is lost, control is kept for `GRACE_S` (a reload
comes back with the same token and keeps it); after that the robot is disarmed if it is armed
and control is free.
"""

from __future__ import annotations

import asyncio
import collections
import concurrent.futures
import contextlib
import json
import secrets
import socket
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, TextIO
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from fuzzydrive import __version__
from fuzzydrive.ui import fields as table
from fuzzydrive.ui.bridge import Bridge, UiError

#: Seconds a commanding page may be gone (closed, reloading, WebSocket lost) before the robot is
#: disarmed and control is released. Stated in the page.
GRACE_S = 2.0
#: Seconds between two batches sent to the pages (25 Hz).
SEND_EVERY_S = 0.04
#: Seconds between two link-state messages (counters, STATUS, control).
LINK_EVERY_S = 0.5
#: Batches a page may have waiting before its oldest are dropped (4 s at 25 Hz).
PAGE_QUEUE = 100
#: Seconds of frames a page gets when it opens (or reloads), so its curves do not start empty.
HISTORY_S = 60.0
#: Commands a read-only page may send: the e-stop is everyone's.
ANYONE = frozenset({"estop", "take", "release", "params_read"})

STATIC = resources.files("fuzzydrive.ui") / "static"


@dataclass(eq=False)
class Page:
    """One open page (one WebSocket)."""

    ws: web.WebSocketResponse
    token: str
    queue: asyncio.Queue[str] = field(default_factory=lambda: asyncio.Queue(PAGE_QUEUE))
    dropped: int = 0
    sent: int = 0

    def put(self, text: str) -> None:
        if self.queue.full():
            with contextlib.suppress(asyncio.QueueEmpty):
                self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(text)


@dataclass
class Station:
    """The server's state: the pages, who commands, the grace timer."""

    bridge: Bridge
    err: TextIO = sys.stderr
    grace_s: float = GRACE_S
    pages: list[Page] = field(default_factory=list)
    commander: str | None = None  # token of the commanding page
    _grace: asyncio.TimerHandle | None = None
    _grace_until: float | None = None
    _table: str = ""
    started: float = field(default_factory=time.time)
    #: The last `HISTORY_S` of batches (bounded: 25 a second).
    history: collections.deque[dict[str, list[list[float]]]] = field(
        default_factory=lambda: collections.deque(maxlen=round(HISTORY_S / SEND_EVERY_S))
    )

    def __post_init__(self) -> None:
        self._table = json.dumps({"type": "table"} | table.page_table())

    # ---- control ----
    def _present(self, token: str) -> bool:
        return any(p.token == token for p in self.pages)

    def control_for(self, page: Page) -> dict[str, Any]:
        return {
            "type": "control",
            "you": self.commander == page.token,
            "taken": self.commander is not None,
            "grace_s": self.grace_s,
            "commander_gone_until": self._grace_until,
            "pages": len(self.pages),
        }

    def send_control(self) -> None:
        for p in self.pages:
            p.put(json.dumps(self.control_for(p)))

    def _commander_gone(self) -> None:
        """The commanding page has been gone for the grace period: disarm, free control."""
        self._grace = self._grace_until = None
        if self.commander is None or self._present(self.commander):
            return
        self.commander = None
        state = self.bridge.state_name()
        text = f"the commanding page has been gone for {self.grace_s:g} s: control is free"
        if state == "armed":
            self.bridge.submit("disarm").add_done_callback(self._disarm_done)
            text += "; disarming the robot"
        print(f"fuzzydrive ui: {text}", file=self.err)
        self.broadcast({"type": "notice", "text": text})
        self.send_control()

    def _disarm_done(self, fut: concurrent.futures.Future[Any]) -> None:
        exc = fut.exception()
        text = (
            "robot disarmed"
            if exc is None
            else f"WARNING: could not disarm the robot ({exc}): power the motors off"
        )
        print(f"fuzzydrive ui: {text}", file=self.err, flush=True)
        self.bridge.events.append({"type": "notice", "text": text})

    def page_left(self, page: Page) -> None:
        self.pages.remove(page)
        if page.token == self.commander and not self._present(page.token):
            loop = asyncio.get_running_loop()
            self._grace_until = time.time() + self.grace_s
            self._grace = loop.call_later(self.grace_s, self._commander_gone)
        self.send_control()

    def page_joined(self, page: Page) -> None:
        self.pages.append(page)
        if self.commander == page.token and self._grace is not None:
            self._grace.cancel()  # the same page came back in time (a reload)
            self._grace = self._grace_until = None
        if self.commander is None:
            self.commander = page.token
        self.send_control()

    # ---- output ----
    def broadcast(self, obj: dict[str, Any]) -> None:
        text = json.dumps(obj)
        for p in self.pages:
            p.put(text)

    def link_message(self) -> dict[str, Any]:
        snap = self.bridge.snapshot()
        snap["type"] = "link"
        snap["dropped_frames"] = self.bridge.dropped_frames
        return snap

    async def pump(self) -> None:
        """Every `SEND_EVERY_S`: the frames received since the last batch, to every page."""
        next_link = 0.0
        frames = self.bridge.frames
        events = self.bridge.events
        frames.clear()  # what arrived while the server started is stale: no page saw it live
        while True:
            await asyncio.sleep(SEND_EVERY_S)
            batch: dict[str, list[list[float]]] = {}
            while frames:
                f = frames.popleft()
                batch.setdefault(f.name, []).append([round(f.t, 4), *f.values])
            now = time.monotonic()
            while events:
                ev = events.popleft()
                if ev["type"] == "params":
                    self.broadcast({"type": "params", "params": self.bridge.param_table()})
                elif ev["type"] == "link":
                    next_link = 0.0
                else:
                    self.broadcast(ev)
            if now >= next_link:
                next_link = now + LINK_EVERY_S
                self.broadcast(self.link_message())
                for p in self.pages:
                    if p.dropped:
                        p.put(json.dumps({"type": "lagging", "dropped": p.dropped}))
            if batch:
                self.history.append(batch)
                self.broadcast({"type": "frames", "now": round(time.time(), 4), "frames": batch})

    def recent(self) -> dict[str, Any]:
        """The history as one batch (for a page that opens)."""
        merged: dict[str, list[list[float]]] = {}
        for b in self.history:
            for name, rows in b.items():
                merged.setdefault(name, []).extend(rows)
        return {"type": "frames", "now": round(time.time(), 4), "frames": merged, "history": True}

    # ---- a page ----
    async def handle_command(self, page: Page, msg: dict[str, Any]) -> dict[str, Any]:
        op = str(msg.get("op", ""))
        reply: dict[str, Any] = {"type": "reply", "id": msg.get("id"), "op": op}
        if op == "take":
            if self.commander not in (None, page.token):
                return reply | {"ok": False, "error": "another page has control"}
            self.commander = page.token
            self.send_control()
            return reply | {"ok": True}
        if op == "release":
            if self.commander == page.token:
                self.commander = None
                self.send_control()
            return reply | {"ok": True}
        if op not in ANYONE and self.commander != page.token:
            return reply | {
                "ok": False,
                "error": "read-only: another page has control (it must release it first)",
            }
        args = msg.get("args") or {}
        if not isinstance(args, dict):
            return reply | {"ok": False, "error": "args must be an object"}
        try:
            result = await asyncio.wrap_future(self.bridge.submit(op, **args))
        except UiError as exc:
            return reply | {"ok": False, "error": str(exc)}
        if op in ("rec_start", "rec_stop"):
            self.broadcast(self.link_message())
        return reply | {"ok": True, "result": result}

    async def websocket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != request.host:
            # another web site open in the same browser must not command the robot
            raise web.HTTPForbidden(text="cross-origin WebSocket refused")
        ws = web.WebSocketResponse(heartbeat=1.0)
        await ws.prepare(request)
        token = request.query.get("token") or secrets.token_hex(8)
        page = Page(ws, token)
        page.put(json.dumps({"type": "welcome", "token": token, "version": __version__}))
        page.put(self._table)
        page.put(json.dumps({"type": "params", "params": self.bridge.param_table()}))
        page.put(json.dumps(self.link_message()))
        page.put(json.dumps(self.recent()))
        self.page_joined(page)
        sender = asyncio.create_task(self._sender(page))
        tasks: set[asyncio.Task[None]] = set()
        try:
            async for m in ws:
                if m.type != WSMsgType.TEXT:
                    continue
                try:
                    msg = json.loads(m.data)
                except json.JSONDecodeError:
                    continue
                if isinstance(msg, dict) and msg.get("type") == "cmd":
                    # a task each, so that a slow command does not hold up the next (an
                    # e-stop); the link thread still runs them in the order they came
                    task = asyncio.create_task(self._command(page, msg))
                    tasks.add(task)
                    task.add_done_callback(tasks.discard)
        finally:
            sender.cancel()
            self.page_left(page)
        return ws

    async def _command(self, page: Page, msg: dict[str, Any]) -> None:
        page.put(json.dumps(await self.handle_command(page, msg)))

    async def _sender(self, page: Page) -> None:
        with contextlib.suppress(ConnectionError, asyncio.CancelledError):
            while not page.ws.closed:
                text = await page.queue.get()
                await page.ws.send_str(text)
                page.sent += 1

    async def log_file(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        if name not in self.bridge.logs():
            raise web.HTTPNotFound(text=f"no log {name}")
        return web.FileResponse(
            self.bridge.log_dir / name,
            headers={"Content-Disposition": f'attachment; filename="{name}"'},
        )

    async def stats(self, request: web.Request) -> web.StreamResponse:
        """Counters of the server (for the benchmark and for curious users)."""
        return web.json_response(
            {
                "pages": [{"sent": p.sent, "dropped": p.dropped} for p in self.pages],
                "host": self.bridge.conn.summary(),
                "buffer_dropped_frames": self.bridge.dropped_frames,
                "uptime_s": round(time.time() - self.started, 3),
            }
        )


async def _index(request: web.Request) -> web.StreamResponse:
    return web.Response(
        text=(STATIC / "index.html").read_text(encoding="utf-8"), content_type="text/html"
    )


async def _no_content() -> web.StreamResponse:
    return web.Response(status=204)


def make_app(station: Station) -> web.Application:
    app = web.Application()
    app.router.add_get("/", _index)
    app.router.add_get("/ws", station.websocket)
    app.router.add_get("/logs/{name}", station.log_file)
    app.router.add_get("/stats", station.stats)
    app.router.add_get("/favicon.ico", lambda r: _no_content())
    app.router.add_static("/static", Path(str(STATIC)))
    return app


async def serve(station: Station, sock: socket.socket) -> None:
    """Serve on ``sock`` until cancelled (Ctrl-C, SIGTERM)."""
    app = make_app(station)
    runner = web.AppRunner(app, handle_signals=False)
    await runner.setup()
    site = web.SockSite(runner, sock, shutdown_timeout=1.0)
    await site.start()
    pump = asyncio.create_task(station.pump())
    try:
        await asyncio.Event().wait()
    finally:
        pump.cancel()
        for p in list(station.pages):
            with contextlib.suppress(Exception):
                await p.ws.close()
        await runner.cleanup()
