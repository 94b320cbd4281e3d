// fuzzydrive ground station: the page. Plain JavaScript, no build step; plots by uPlot.
// Field names come from the server's table (fuzzydrive/ui/fields.py): none is written here.
"use strict";

const $ = (id) => document.getElementById(id);
const COLORS = ["#2563eb", "#dc2626", "#16a34a", "#9333ea", "#ea580c", "#0891b2"];
const KEEP_S = 660;            // data kept in the page (the longest window and a margin)
const RENDER_MS = 50;          // redraw at most 20 times a second

const fd = {                   // state, also read by the tests
  table: null, store: {}, params: [], control: null, link: null, state: null,
  frames: 0, renders: 0, pathPoints: 0, paused: false, window: 30, lagMs: null,
  ws: null, nextId: 1, pending: {},
};
window.fd = fd;

// ---- data ----
function storeFor(name) {
  let s = fd.store[name];
  if (!s) {
    const n = fd.table.messages[name].fields.length;
    s = fd.store[name] = { t: [], cols: Array.from({ length: n }, () => []), last: null };
  }
  return s;
}
function col(msg, field) { return fd.table.messages[msg].fields.indexOf(field); }

function addFrames(batch, now) {
  for (const [name, rows] of Object.entries(batch)) {
    if (!fd.table.messages[name]) continue;
    const s = storeFor(name);
    for (const r of rows) {
      s.t.push(r[0]);
      for (let i = 1; i < r.length; i++) s.cols[i - 1].push(r[i]);
      s.last = r;
      fd.frames++;
    }
    const tmax = s.t[s.t.length - 1];
    if (s.t.length > 1000 && s.t[0] < tmax - KEEP_S * 1.2) {
      const k = lowerBound(s.t, tmax - KEEP_S);
      s.t.splice(0, k);
      for (const c of s.cols) c.splice(0, k);
    }
    fd.lagMs = Math.round((now - s.t[s.t.length - 1]) * 1000);
  }
}
function lowerBound(a, x) {
  let lo = 0, hi = a.length;
  while (lo < hi) { const m = (lo + hi) >> 1; if (a[m] < x) lo = m + 1; else hi = m; }
  return lo;
}
function value(msg, field) {
  const s = fd.store[msg];
  if (!s || !s.last) return null;
  const i = col(msg, field);
  return i < 0 ? null : s.last[i + 1];
}
function enumName(msg, field, v) {
  const e = fd.table.messages[msg].enums[field];
  return e && e[v] !== undefined ? e[v] : String(v);
}
function statusValue(role) {
  const s = fd.table.status[role];
  return s ? value(s.message, s.field) : null;
}
function statusText(role) {
  const s = fd.table.status[role];
  const v = statusValue(role);
  return v === null ? "?" : enumName(s.message, s.field, v);
}

// ---- plots ----
const plots = [];
function makePlots() {
  const box = $("plots");
  for (const p of fd.table.plots) {
    const div = document.createElement("div");
    div.className = "panel plot";
    div.id = "plot-" + p.id;
    div.innerHTML = `<h3>${p.title} <span class="hint">[${p.unit}]</span></h3>`;
    box.appendChild(div);
    const opts = {
      width: 480, height: 200,
      scales: { x: { time: true } },
      series: [{}].concat(p.series.map((s, i) => ({ label: s.label, stroke: COLORS[i % COLORS.length], width: 1.5 }))),
      axes: [{}, { size: 60 }],
      cursor: { drag: { x: true, y: false } },
      hooks: { setSelect: [() => { if (!fd.paused) setPaused(true); }] },
      legend: { live: true },
    };
    const data = [[]].concat(p.series.map(() => []));
    const u = new uPlot(opts, data, div);
    plots.push({ def: p, u, div });
  }
  fitPlots();
  window.addEventListener("resize", fitPlots);
}
function fitPlots() {
  for (const p of plots) p.u.setSize({ width: Math.max(300, p.div.clientWidth - 18), height: 200 });
}
function windowed(msg) {
  const s = fd.store[msg];
  if (!s || !s.t.length) return null;
  const tmax = s.t[s.t.length - 1];
  const k = lowerBound(s.t, tmax - fd.window);
  return { s, k };
}
function renderPlots() {
  for (const p of plots) {
    const w = windowed(p.def.message);
    if (!w) continue;
    const data = [w.s.t.slice(w.k)];
    for (const ser of p.def.series) {
      const i = col(ser.message, ser.field);
      data.push(w.s.cols[i].slice(w.k).map((v) => v * ser.scale));
    }
    p.u.setData(data);
  }
}
function renderPath() {
  const cv = $("path"), g = cv.getContext("2d");
  const W = cv.clientWidth || 480, H = Math.round(W * 0.75);
  if (cv.width !== W) { cv.width = W; cv.height = H; }
  g.clearRect(0, 0, cv.width, cv.height);
  const lines = [];
  for (const [kind, color] of [["reference", "#9ca3af"], ["truth", "rgba(220, 38, 38, 0.55)"], ["odometry", "#2563eb"]]) {
    const [sx, sy] = fd.table.path[kind];
    const w = windowed(sx.message);
    if (!w) continue;
    const ix = col(sx.message, sx.field), iy = col(sy.message, sy.field);
    const xs = w.s.cols[ix].slice(w.k).map((v) => v * sx.scale);
    const ys = w.s.cols[iy].slice(w.k).map((v) => v * sy.scale);
    lines.push({ kind, color, xs, ys });
  }
  if (!lines.length) return;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const l of lines) for (let i = 0; i < l.xs.length; i++) {
    x0 = Math.min(x0, l.xs[i]); x1 = Math.max(x1, l.xs[i]); y0 = Math.min(y0, l.ys[i]); y1 = Math.max(y1, l.ys[i]);
  }
  const span = Math.max(x1 - x0, y1 - y0, 0.5) * 1.15;
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const sc = Math.min(cv.width, cv.height) / span;
  const px = (x) => cv.width / 2 + (x - cx) * sc, py = (y) => cv.height / 2 - (y - cy) * sc;
  // grid every 0.1/0.5/1 m
  const step = span > 4 ? 1 : span > 1.5 ? 0.5 : 0.1;
  g.strokeStyle = "#e5e7eb"; g.lineWidth = 1; g.fillStyle = "#9ca3af"; g.font = "10px sans-serif";
  for (let x = Math.ceil((cx - span) / step) * step; x < cx + span; x += step) {
    g.beginPath(); g.moveTo(px(x), 0); g.lineTo(px(x), cv.height); g.stroke();
    g.fillText(x.toFixed(1), px(x) + 2, cv.height - 3);
  }
  for (let y = Math.ceil((cy - span) / step) * step; y < cy + span; y += step) {
    g.beginPath(); g.moveTo(0, py(y)); g.lineTo(cv.width, py(y)); g.stroke();
    g.fillText(y.toFixed(1), 2, py(y) - 2);
  }
  let points = 0;
  for (const l of lines) {
    g.strokeStyle = l.color; g.lineWidth = { reference: 2.5, truth: 4, odometry: 1.5 }[l.kind];
    g.setLineDash(l.kind === "reference" ? [6, 4] : []);
    g.beginPath();
    for (let i = 0; i < l.xs.length; i++) {
      if (i === 0) g.moveTo(px(l.xs[i]), py(l.ys[i])); else g.lineTo(px(l.xs[i]), py(l.ys[i]));
    }
    g.stroke();
    if (l.kind === "odometry") points = l.xs.length;
  }
  g.setLineDash([]);
  const odo = lines.find((l) => l.kind === "odometry");
  const th = statusValue("theta");
  if (odo && odo.xs.length && th !== null) {      // the robot: a triangle at its pose
    const x = px(odo.xs[odo.xs.length - 1]), y = py(odo.ys[odo.ys.length - 1]);
    const a = -th * fd.table.status.theta.scale;
    g.fillStyle = "#1d4ed8"; g.beginPath();
    g.moveTo(x + 12 * Math.cos(a), y + 12 * Math.sin(a));
    g.lineTo(x + 7 * Math.cos(a + 2.5), y + 7 * Math.sin(a + 2.5));
    g.lineTo(x + 7 * Math.cos(a - 2.5), y + 7 * Math.sin(a - 2.5));
    g.closePath(); g.fill();
  }
  fd.pathPoints = points;
}
let lastRender = 0, dirty = false;
function frameLoop(ts) {
  if (dirty && !fd.paused && ts - lastRender >= RENDER_MS) {
    lastRender = ts; dirty = false;
    renderPlots(); renderPath(); fd.renders++;
  }
  requestAnimationFrame(frameLoop);
}
function setPaused(p) {
  fd.paused = p;
  $("pause").textContent = p ? "Resume" : "Pause";
  if (!p) dirty = true;
}

// ---- status ----
function renderStatus() {
  const state = statusText("state");
  fd.state = state;
  const st = $("state");
  const fault = statusText("fault");
  st.textContent = state === "fault" && fault !== "?" ? `fault: ${fault}` : state;
  st.className = "badge " + ({ armed: "armed", disarmed: "ok", estop: "bad", fault: "bad" }[state] || "");
  $("mode").textContent = `${statusText("controller")} / ${statusText("inner")}`;
  $("traj").textContent = `${statusText("traj_kind")}: ${statusText("traj_state")}`;
}
function renderCounters() {
  if (!fd.table) return;
  const l = fd.link || {}, h = l.host || {}, s = l.status || {};
  const flagsRole = fd.table.status.flags;
  let flags = "?";
  const fv = statusValue("flags");
  if (fv !== null) {
    const bits = fd.table.messages[flagsRole.message].bits[flagsRole.field] || {};
    flags = Object.entries(bits).filter(([b]) => fv & Number(b)).map(([, n]) => n).join(", ") || "none";
  }
  const t = statusValue("t");
  const rows = [
    ["port", l.port], ["firmware", l.hello], ["robot time", t === null ? "?" : (t * fd.table.status.t.scale).toFixed(2) + " s"],
    ["flags", flags],
    ["lost frames (host)", h.lost_frames], ["CRC errors (host)", h.crc_errors], ["framing errors (host)", h.framing_errors],
    ["reconnects", h.reconnects],
    ["CRC errors (robot)", statusValue("crc_errors")], ["tick overruns", statusValue("overruns")],
    ["TX dropped (robot)", statusValue("dropped_tx")],
    ["parameters from", s.param_source === undefined ? "?" : ["defaults", "EEPROM", "modified"][s.param_source] || s.param_source],
    ["display lag", fd.lagMs === null ? "?" : fd.lagMs + " ms"],
  ];
  $("counters").innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v === undefined || v === null ? "?" : esc(String(v))}</td></tr>`).join("");
}
function esc(s) { return s.replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c])); }
function notice(text, cls) {
  const li = document.createElement("li");
  li.textContent = new Date().toLocaleTimeString() + "  " + text;
  if (cls) li.className = cls;
  const ul = $("notices");
  ul.insertBefore(li, ul.firstChild);
  while (ul.children.length > 50) ul.removeChild(ul.lastChild);
}
function renderLink() {
  const l = fd.link;
  const b = $("link");
  if (!fd.ws || fd.ws.readyState !== 1) {
    b.textContent = "ground station: disconnected"; b.className = "badge bad";
  } else if (l && l.link === "connected") {
    b.textContent = "robot: connected" + (l.simulator ? " (simulator)" : ""); b.className = "badge ok";
  } else if (l && l.link === "lost") {
    b.textContent = "robot: port lost"; b.className = "badge bad";
  } else { b.textContent = "robot: connecting"; b.className = "badge warn"; }
  const banner = $("banner");
  if (!fd.ws || fd.ws.readyState !== 1) {
    banner.hidden = false;
    banner.textContent = `Connection to the ground station lost; reconnecting. If this page stays away for more than ${graceS()} s the robot is disarmed.`;
  } else if (l && l.link === "lost") {
    banner.hidden = false;
    banner.textContent = `The robot's port is lost (${l.link_detail}); waiting for it to come back. Commands are refused meanwhile.`;
  } else banner.hidden = true;
  if (l) {
    $("rec_state").textContent = l.recording ? "recording to " + l.recording : "not recording";
    $("logs").innerHTML = (l.logs || []).map((n) => `<li><a href="/logs/${encodeURIComponent(n)}" download="${esc(n)}">${esc(n)}</a>` +
      (n === l.recording ? ' <span class="hint">(recording: the rows so far)</span>' : "") + "</li>").join("");
  }
  renderCounters();
}
function graceS() { return fd.control ? fd.control.grace_s : 2; }
function renderControl() {
  const c = fd.control;
  const b = $("control");
  if (!c) return;
  if (c.you) { b.textContent = "you have control"; b.className = "badge ok"; }
  else if (c.taken) { b.textContent = "read-only: another page has control"; b.className = "badge warn"; }
  else { b.textContent = "read-only: control is free"; b.className = "badge warn"; }
  $("take").hidden = c.you || c.taken;
  $("release").hidden = !c.you;
  $("grace").textContent = c.you
    ? `Closing this page or losing its connection for more than ${c.grace_s} s disarms the robot.`
    : "Any page can e-stop.";
  for (const el of document.querySelectorAll(".cmd")) el.disabled = !c.you;
  for (const el of document.querySelectorAll("#params tbody input, #params tbody select")) el.disabled = !c.you;
}

// ---- parameters ----
function renderParams(list) {
  fd.params = list;
  const tb = document.querySelector("#params tbody");
  if (tb.children.length !== list.length) {
    tb.innerHTML = "";
    for (const p of list) {
      const tr = document.createElement("tr");
      tr.dataset.name = p.name;
      const input = p.enum
        ? `<select>${p.enum.map((e) => `<option>${e}</option>`).join("")}</select>`
        : `<input type="text" inputmode="decimal">`;
      tr.innerHTML = `<td><code>${p.name}</code></td><td class="val">${input}</td><td>${esc(p.unit)}</td>` +
        `<td>${esc(p.range)}</td><td>${esc(String(p.default))}</td><td class="res"></td><td class="desc">${esc(p.description)}</td>`;
      const el = tr.querySelector("input, select");
      const send = () => setParam(p.name, el.value, tr);
      if (p.enum) el.addEventListener("change", send);
      else el.addEventListener("keydown", (e) => { if (e.key === "Enter") { e.preventDefault(); send(); } });
      tb.appendChild(tr);
    }
  }
  // A box shows the robot's value when that value changes; a refresh with the value unchanged
  // leaves what the user typed there (focused or not) alone.
  for (const p of list) {
    const tr = tb.querySelector(`tr[data-name="${p.name}"]`);
    const el = tr.querySelector("input, select");
    const v = p.value === null ? "" : String(p.value);
    if (tr.dataset.shown !== v && document.activeElement !== el && tr.dataset.busy !== "1") {
      el.value = v; tr.dataset.shown = v;
    }
  }
  const cm = list.find((p) => p.name === "controller_mode"), im = list.find((p) => p.name === "inner_mode");
  if (cm) fill($("controller"), cm.enum, cm.value);
  if (im) fill($("inner"), im.enum, im.value);
  renderControl();
}
function fill(sel, names, v) {
  if (sel.options.length !== names.length) sel.innerHTML = names.map((n) => `<option>${n}</option>`).join("");
  if (document.activeElement !== sel && v !== null) sel.value = v;
}
function setParam(name, v, tr) {
  const res = tr.querySelector(".res");
  res.textContent = "sending…"; res.className = "res";
  tr.dataset.busy = "1";
  command("param_set", { name, value: v }).then((r) => {
    tr.dataset.busy = "0";
    if (r.ok) {
      res.textContent = "✓ " + r.result.value; res.className = "res ok";
      tr.querySelector("input, select").value = tr.dataset.shown = String(r.result.value);
    } else { res.textContent = r.error; res.className = "res refused"; }
  });
}

// ---- commands ----
function command(op, args) {
  return new Promise((resolve) => {
    if (!fd.ws || fd.ws.readyState !== 1) { resolve({ ok: false, error: "not connected to the ground station" }); return; }
    const id = fd.nextId++;
    fd.pending[id] = resolve;
    fd.ws.send(JSON.stringify({ type: "cmd", id, op, args: args || {} }));
  });
}
function act(op, args) {
  return command(op, args).then((r) => {
    if (r.ok) notice(op.replace("_", " ") + ": ok" + (r.result && typeof r.result === "string" ? " (" + r.result + ")" : ""));
    else notice(op.replace("_", " ") + ": " + r.error, "error");
    return r;
  });
}
function estop() { act("estop"); }

function wire() {
  $("estop").addEventListener("click", estop);
  document.addEventListener("keydown", (e) => { if (e.key === "Escape") { e.preventDefault(); estop(); } });
  for (const op of ["arm", "disarm", "clear_fault", "stop_trajectory", "rec_start", "rec_stop",
    "param_save", "param_load", "param_reset", "params_read", "take", "release"]) {
    $(op).addEventListener("click", (e) => { e.preventDefault(); act(op); });
  }
  $("set_mode").addEventListener("click", () => act("mode", { controller: $("controller").value, inner: $("inner").value }));
  $("trajform").addEventListener("submit", (e) => {
    e.preventDefault();
    const args = Object.fromEntries(new FormData($("trajform")).entries());
    act("start", args);
  });
  const kindSel = $("t_kind");
  const showFields = () => {
    for (const l of document.querySelectorAll("#trajform label[data-for]")) l.hidden = !l.dataset.for.split(" ").includes(kindSel.value);
  };
  kindSel.addEventListener("change", showFields); showFields();
  $("pause").addEventListener("click", () => setPaused(!fd.paused));
  $("window").addEventListener("change", (e) => { fd.window = Number(e.target.value); dirty = true; if (fd.paused) { renderPlots(); renderPath(); } });
}

// ---- the WebSocket ----
function connect() {
  const token = sessionStorage.getItem("fd-token") || "";
  const ws = new WebSocket(`ws://${location.host}/ws` + (token ? "?token=" + encodeURIComponent(token) : ""));
  fd.ws = ws;
  ws.onopen = () => renderLink();
  ws.onclose = () => {
    for (const r of Object.values(fd.pending)) r({ ok: false, error: "connection lost" });
    fd.pending = {};
    renderLink();
    setTimeout(connect, 500);
  };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    switch (m.type) {
      case "welcome": sessionStorage.setItem("fd-token", m.token); break;
      case "table": if (!fd.table) { fd.table = m; makePlots(); } break;
      case "frames":
        if (m.history) {            // the server's recent frames, when this page (re)opens
          for (const [name, rows] of Object.entries(m.frames)) {   // only what this page lacks
            const s = fd.store[name], last = s && s.t.length ? s.t[s.t.length - 1] : -Infinity;
            m.frames[name] = rows.filter((r) => r[0] > last);
          }
          addFrames(m.frames, Date.now() / 1000); fd.lagMs = null; dirty = true; break;
        }
        addFrames(m.frames, Date.now() / 1000);
        dirty = true; renderStatus(); break;
      case "link": fd.link = m; renderLink(); break;
      case "params": renderParams(m.params); break;
      case "control": fd.control = m; renderControl(); break;
      case "reply": { const r = fd.pending[m.id]; delete fd.pending[m.id]; if (r) r(m); break; }
      case "notice": notice(m.text); break;
      case "lagging": $("rate").textContent = `this page fell behind: ${m.dropped} updates skipped`; break;
    }
  };
}
wire();
connect();
requestAnimationFrame(frameLoop);
setInterval(() => { if (fd.table) renderCounters(); }, 1000);
