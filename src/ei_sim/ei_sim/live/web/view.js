// The live view of an EI foraging run: a Foxglove WebSocket client (protocol
// foxglove.sdk.v1 / foxglove.websocket.v1) that decodes the CDR of the few topics it
// draws.  No build step, no dependency: shipped with the package, served by
// `ei-forage launch --view` or `ei-forage view --connect ws://...`.
"use strict";

const TOPICS = ["/world/robots", "/world/pucks", "/world/markers", "/trial/summary"];
const JSON_TOPICS = ["/ei/progress", "/ei/run"]; // the run's progress (method shares) and its settings
const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];

// ---------------------------------------------------------------- CDR (XCDR1, LE)
class Cdr {
  constructor(bytes) {
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.bytes = bytes;
    if (bytes.byteLength < 4 || bytes[1] !== 1) throw new Error("not little-endian CDR");
    this.pos = 4; // after the encapsulation header; alignment is relative to here
  }
  align(n) { const r = (this.pos - 4) % n; if (r) this.pos += n - r; }
  need(n) { if (this.pos + n > this.bytes.byteLength) throw new Error("CDR ends early"); }
  u8() { this.need(1); return this.view.getUint8(this.pos++); }
  i32() { this.align(4); this.need(4); const v = this.view.getInt32(this.pos, true); this.pos += 4; return v; }
  u32() { this.align(4); this.need(4); const v = this.view.getUint32(this.pos, true); this.pos += 4; return v; }
  f32() { this.align(4); this.need(4); const v = this.view.getFloat32(this.pos, true); this.pos += 4; return v; }
  f64() { this.align(8); this.need(8); const v = this.view.getFloat64(this.pos, true); this.pos += 8; return v; }
  string() {
    const n = this.u32(); this.need(n);
    const s = new TextDecoder().decode(this.bytes.subarray(this.pos, this.pos + Math.max(0, n - 1)));
    this.pos += n; return s;
  }
  bytesSeq() { const n = this.u32(); this.need(n); this.pos += n; }
  stamp() { const sec = this.i32(); const nsec = this.u32(); return sec + nsec * 1e-9; }
  header() { const t = this.stamp(); this.string(); return t; }
}

function decodePoseArray(bytes) {
  const r = new Cdr(bytes);
  const stamp = r.header();
  const n = r.u32();
  const poses = [];
  for (let i = 0; i < n; i++) {
    const x = r.f64(), y = r.f64(), z = r.f64();
    const qx = r.f64(), qy = r.f64(), qz = r.f64(), qw = r.f64();
    poses.push({ x, y, z, yaw: 2 * Math.atan2(qz, qw) });
  }
  return { stamp, poses };
}

function decodeMarkerArray(bytes) {
  const r = new Cdr(bytes);
  const n = r.u32();
  const markers = [];
  for (let k = 0; k < n; k++) {
    const m = { stamp: r.header() };
    m.ns = r.string(); m.id = r.i32(); m.type = r.i32(); m.action = r.i32();
    m.position = [r.f64(), r.f64(), r.f64()]; r.f64(); r.f64(); r.f64(); r.f64();
    m.scale = [r.f64(), r.f64(), r.f64()];
    m.color = [r.f32(), r.f32(), r.f32(), r.f32()];
    r.i32(); r.u32(); r.u8(); // lifetime, frame_locked
    const np = r.u32(); m.points = [];
    for (let i = 0; i < np; i++) m.points.push([r.f64(), r.f64(), r.f64()]);
    const nc = r.u32(); m.colors = [];
    for (let i = 0; i < nc; i++) m.colors.push([r.f32(), r.f32(), r.f32(), r.f32()]);
    r.string(); r.header(); r.string(); r.bytesSeq(); // texture_resource, texture
    const nuv = r.u32(); for (let i = 0; i < nuv; i++) { r.f32(); r.f32(); }
    m.text = r.string(); r.string(); r.string(); r.bytesSeq(); r.u8(); // mesh
    markers.push(m);
  }
  return markers;
}

function decodeString(bytes) { return new Cdr(bytes).string(); }

// ---------------------------------------------------------------- state and drawing
const state = {
  connected: false, robots: [], pucks: [], markers: {}, delivered: 0, carried: 0, simTime: 0,
  summary: null, robotsDrawn: 0, carriedDrawn: 0, frames: 0, missed: 0, lastStamp: null, period: null,
  messages: 0, errors: 0, channels: 0, run: null, progress: null, markersStamp: null,
  playback: null, // {paused, speed} once the server offers playback control (replay)
};
window.eiView = state; // read by the browser test
// the project's palette (ei_msgs_py.palette), from config.json; these stand in until it came
let palette = { foraging: "rgba(51,115,230,1)", puck: "rgba(255,140,0,1)", dead: "rgba(38,38,38,1)",
                methods: {} };

// The robots' colours are the rows of the shares table (one row a colour: its name, how
// many robots show it, their share), so the key below it holds only what the table does
// not: a robot out of fuel, a free puck, a carried one (drawn on its robot, ringed).
function drawKey() {
  const rows = [["out of fuel", palette.dead, ""], ["puck", palette.puck, ""],
                ["puck carried", palette.puck, "ring"]];
  document.getElementById("key").innerHTML =
    rows.map(([n, c, cls]) => `<p><span class="${cls}" style="background:${c}"></span>${n}</p>`).join("");
}

function robotColour(method) {
  return method === "foraging" ? palette.foraging : (palette.methods[method] || "#999");
}

function drawShares() {
  const prog = state.progress;
  const rows = prog && prog.shares ? prog.shares
    : ["foraging", ...Object.keys(palette.methods)].map(method => ({ method, robots: null, share: null }));
  document.getElementById("shares").innerHTML = rows.map(r =>
    `<tr><td><span class="dot" style="background:${robotColour(r.method)}"></span>${r.method}</td>` +
    `<td>${r.robots ?? "-"}</td><td>${r.share === null ? "" : Math.round(100 * r.share) + "%"}</td></tr>`).join("");
  if (prog) document.getElementById("sharesTick").textContent = `at ${prog.sim_time_s.toFixed(1)} s`;
}

function css(c) {
  return `rgba(${Math.round(c[0] * 255)},${Math.round(c[1] * 255)},${Math.round(c[2] * 255)},${c[3]})`;
}

function draw() {
  const canvas = document.getElementById("arena");
  const g = canvas.getContext("2d");
  const arena = state.markers.arena;
  let size = 5;
  if (arena && arena.points.length) size = Math.max(...arena.points.map(p => Math.max(p[0], p[1]))) || 5;
  const s = canvas.width / size;
  const X = x => x * s, Y = y => canvas.height - y * s; // the arena's corner at the bottom left
  g.clearRect(0, 0, canvas.width, canvas.height);
  const home = state.markers.home;
  if (home) {
    g.fillStyle = css(home.color);
    g.beginPath(); g.arc(X(home.position[0]), Y(home.position[1]), home.scale[0] / 2 * s, 0, 2 * Math.PI); g.fill();
  }
  if (arena) {
    g.strokeStyle = css(arena.color); g.lineWidth = 3; g.beginPath();
    arena.points.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
    g.stroke();
  }
  const pm = state.markers.pucks;
  const pr = pm ? pm.scale[0] / 2 : 0.0762;
  g.fillStyle = palette.puck;
  for (const p of state.pucks) {
    if (p.z !== 0) continue; // carried ones are drawn on their robots, delivered ones not at all
    g.beginPath(); g.arc(X(p.x), Y(p.y), Math.max(2, pr * s), 0, 2 * Math.PI); g.fill();
  }
  const rm = state.markers.robots;
  const rr = rm ? rm.scale[0] / 2 : 0.247;
  let drawn = 0;
  state.robots.forEach((p, i) => {
    g.fillStyle = rm && rm.colors[i] ? css(rm.colors[i]) : palette.foraging;
    g.beginPath(); g.arc(X(p.x), Y(p.y), rr * s, 0, 2 * Math.PI); g.fill();
    g.strokeStyle = "#000"; g.lineWidth = 2; g.beginPath();
    g.moveTo(X(p.x), Y(p.y)); g.lineTo(X(p.x + rr * Math.cos(p.yaw)), Y(p.y + rr * Math.sin(p.yaw)));
    g.stroke();
    drawn++;
  });
  state.robotsDrawn = drawn;
  // carried pucks over the robots that hold them (a carried puck is at its robot's centre), ringed
  let carried = 0;
  for (const p of state.pucks) {
    if (p.z !== 1) continue;
    g.fillStyle = palette.puck; g.strokeStyle = "#000"; g.lineWidth = 1.5;
    g.beginPath(); g.arc(X(p.x), Y(p.y), Math.max(3, pr * s), 0, 2 * Math.PI); g.fill(); g.stroke();
    carried++;
  }
  state.carriedDrawn = carried;
  state.frames++;
  document.getElementById("delivered").textContent = String(state.delivered);
  document.getElementById("carried").textContent = String(state.carried);
  document.getElementById("time").textContent = state.simTime.toFixed(1);
  document.getElementById("robots").textContent = String(drawn);
  document.getElementById("missed").textContent = String(state.missed);
  const run = state.run;
  if (run) {
    document.getElementById("run").textContent =
      `selector ${run.selector ?? "?"}, seed ${run.seed ?? "?"}, ${run.robots ?? "?"} robots, ` +
      `cost ${run.cost ?? "?"}, world ${run.world ?? "?"}` + (run.source === "replay" ? " (replayed)" : "");
  }
  drawShares();
  if (state.markersStamp !== null) document.getElementById("colours").textContent = state.markersStamp.toFixed(1);
  if (state.summary) {
    document.getElementById("summary").textContent =
      `trial over: ${state.summary.pucks_delivered} pucks delivered (the run's summary)`;
  }
}

let dirty = false;
function redraw() { if (!dirty) { dirty = true; requestAnimationFrame(() => { dirty = false; draw(); }); } }

// ---------------------------------------------------------------- the protocol
function onMessageData(topic, payload) {
  state.messages++;
  try {
    if (topic === "/world/robots") {
      const m = decodePoseArray(payload);
      if (state.lastStamp !== null) {
        const dt = m.stamp - state.lastStamp;
        if (dt > 0 && (state.period === null || dt < state.period)) state.period = dt;
        if (state.period) state.missed += Math.max(0, Math.round(dt / state.period) - 1);
      }
      state.lastStamp = m.stamp; state.simTime = m.stamp; state.robots = m.poses;
    } else if (topic === "/world/pucks") {
      const m = decodePoseArray(payload);
      state.pucks = m.poses;
      state.delivered = m.poses.filter(p => p.z === 2).length;
      state.carried = m.poses.filter(p => p.z === 1).length;
    } else if (topic === "/world/markers") {
      for (const mk of decodeMarkerArray(payload)) { state.markers[mk.ns] = mk; state.markersStamp = mk.stamp; }
    } else if (topic === "/ei/progress") {
      state.progress = JSON.parse(new TextDecoder().decode(payload));
    } else if (topic === "/ei/run") {
      state.run = JSON.parse(new TextDecoder().decode(payload));
    } else if (topic === "/trial/summary") {
      state.summary = JSON.parse(decodeString(payload));
    }
  } catch (e) {
    state.errors++;
    console.error(topic, e);
  }
  redraw();
}

function connect(url) {
  const status = document.getElementById("status");
  document.getElementById("server").textContent = url;
  const ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const subs = new Map(); // subscription id -> topic
  let nextId = 1;
  ws.onopen = () => { state.connected = true; status.textContent = "connected"; status.className = "ok"; };
  ws.onmessage = ev => {
    if (typeof ev.data === "string") {
      const msg = JSON.parse(ev.data);
      if (msg.op === "serverInfo" && (msg.capabilities || []).includes("playbackControl")) {
        showControls(ws);
      } else if (msg.op === "advertise") {
        const wanted = [];
        for (const ch of msg.channels) {
          if ((TOPICS.includes(ch.topic) && ch.encoding === "cdr") ||
              (JSON_TOPICS.includes(ch.topic) && ch.encoding === "json")) {
            const id = nextId++;
            subs.set(id, ch.topic);
            wanted.push({ id, channelId: ch.id });
          }
        }
        state.channels += wanted.length;
        if (wanted.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions: wanted }));
      }
      return;
    }
    const view = new DataView(ev.data);
    if (view.getUint8(0) === 5 && view.byteLength >= 14) { // playback state: status, time, speed
      onPlaybackState(view.getUint8(1) === 1, view.getFloat32(10, true));
      return;
    }
    if (view.getUint8(0) !== 1) return; // 1 = message data
    const topic = subs.get(view.getUint32(1, true));
    if (topic) onMessageData(topic, new Uint8Array(ev.data, 13));
  };
  ws.onclose = () => {
    state.connected = false;
    status.textContent = state.summary ? "run over (server closed)" : "disconnected; retrying...";
    status.className = "wait";
    if (!state.summary) setTimeout(() => connect(url), 1000);
  };
}

// ---------------------------------------------------------------- playback (replay --foxglove)
// the protocol's Playback Control Request: opcode 3, command (0 play, 1 pause), speed
// (f32), had_seek (u8), seek time (u64), request id (u32 length + UTF-8)
function playbackRequest(ws, paused, speed) {
  const id = new TextEncoder().encode(`ei-view-${Date.now()}`);
  const buf = new ArrayBuffer(1 + 1 + 4 + 1 + 8 + 4 + id.length);
  const v = new DataView(buf);
  v.setUint8(0, 3); v.setUint8(1, paused ? 1 : 0); v.setFloat32(2, speed, true);
  v.setUint8(6, 0); v.setBigUint64(7, 0n, true); v.setUint32(15, id.length, true);
  new Uint8Array(buf, 19).set(id);
  ws.send(buf);
  onPlaybackState(paused, speed);
}

function onPlaybackState(paused, speed) {
  state.playback = { paused, speed };
  document.getElementById("pause").textContent = paused ? "resume" : "pause";
  const sel = document.getElementById("speed");
  if (SPEEDS.includes(speed)) sel.value = String(speed);
}

function showControls(ws) {
  const speed = document.getElementById("speed");
  speed.innerHTML = SPEEDS.map(s => `<option value="${s}"${s === 1 ? " selected" : ""}>${s}x</option>`).join("");
  if (!state.playback) state.playback = { paused: false, speed: 1 };
  document.getElementById("pause").onclick = () =>
    playbackRequest(ws, !state.playback.paused, state.playback.speed);
  speed.onchange = () => playbackRequest(ws, state.playback.paused, Number(speed.value));
  document.getElementById("controls").style.display = "block";
}

fetch("config.json").then(r => r.json()).then(cfg => {
  if (cfg.palette) palette = cfg.palette;
  drawKey();
  let url = cfg.ws;
  const q = new URLSearchParams(location.search).get("ws");
  if (q) url = q;
  connect(url.replace("//0.0.0.0:", `//${location.hostname}:`));
  draw();
});
