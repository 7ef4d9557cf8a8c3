// uavpatrol ground station page. Plain JS, no libraries, nothing from the internet.
// World frame: ENU metres (x east, y north), yaw CCW from east (geometry/conventions.py).
// Screen: px, y down. The map view maps world -> screen by a centre and a scale [px/m].
"use strict";

const PROTOCOL_VERSION = 2;
const CLOSE_UNAUTHORISED = 4401, CLOSE_FORBIDDEN = 4403;
const BACKOFF_MIN_MS = 250, BACKOFF_MAX_MS = 8000;
const CHART_SECONDS = 60;
const HIT_RADIUS_PX = 14;
const TELEMETRY_STALE_MS = 2000;   // no telemetry this long: the drone's values grey out, link "none"
const VIDEO_STALE_MS = 1000;       // no camera frame this long: "no video"
const CONTROL_TYPES = new Set(["instruction_place", "instruction_move", "instruction_delete", "button", "phrase",
  "patrol_start", "patrol_stop"]);
const $ = (id) => document.getElementById(id);

// ---- state the page holds (rebuilt from the station's snapshot on every (re)connect) ----
const station = {
  state: {
    telemetry: null, prediction: null, command: null, status: null,
    instructions: [], warnings: [], session: {}, options: {}, map: { kind: "none" },
    route: null,   // the patrol's planned route (session.route): line, instructions, length_m
    authorised: false, tokenRequired: false,
  },
  track: { xy: new Float64Array(2 * 4096), size: 0 },
  history: [],   // [time_s, direction, translation]
  scores: [],    // [direction score, translation score], one per 10 Hz step (simulated patrols)
  metrics: { connects: 0, frames: 0, lastFrameIndex: -1, inputLatencies: [], frameTimes: [], rtts: [] },
  heard: { telemetryMs: null, frameMs: null },   // page clock when the last of each arrived
  overlay: { home: null, scaleBar: null, route: null, routeInstructions: [] },   // what the map drew last (for tests)
  ws: null,
};
window.station = station;   // for the console and the end-to-end tests

const view = { cx: 0, cy: 0, scale: 1, width: 1, height: 1, fitted: false, onDrone: false };
const FLIGHT_VIEW_M = 400;   // what the map shows across when a flight begins [m]
const dirty = { base: true, track: true, overlay: true, charts: true };
let mapImage = null, mapInverse = null, trackDrawn = 0;
let drag = null;   // {kind: "pan"|"marker", id, startX, startY, moved, cx, cy}

// ---- world <-> screen ----------------------------------------------------------------------
function toScreen(x, y) {
  return [(x - view.cx) * view.scale + view.width / 2, -(y - view.cy) * view.scale + view.height / 2];
}
function toWorld(sx, sy) {
  return [(sx - view.width / 2) / view.scale + view.cx, -(sy - view.height / 2) / view.scale + view.cy];
}
function invertAffine([a, b, c, d, e, f]) {
  const det = a * e - b * d;
  return [e / det, -b / det, (b * f - c * e) / det, -d / det, a / det, (c * d - a * f) / det];
}

// ---- map layers ----------------------------------------------------------------------------
const canvases = ["map-base", "map-track", "map-overlay"].map($);
const [baseCtx, trackCtx, overlayCtx] = canvases.map((c) => c.getContext("2d"));

function resize() {
  const rect = $("map-wrap").getBoundingClientRect();
  view.width = Math.max(1, Math.round(rect.width));
  view.height = Math.max(1, Math.round(rect.height));
  for (const c of canvases) { c.width = view.width; c.height = view.height; }
  if (!view.fitted) fitView();
  markAll();
}

function markAll() { dirty.base = dirty.track = dirty.overlay = true; }

function mapBounds() {
  const m = station.state.map;
  if (m.kind === "image" && mapInverse) {
    const corners = [[-0.5, -0.5], [m.width_px - 0.5, -0.5], [-0.5, m.height_px - 0.5], [m.width_px - 0.5, m.height_px - 0.5]]
      .map(([u, v]) => [mapInverse[0] * u + mapInverse[1] * v + mapInverse[2], mapInverse[3] * u + mapInverse[4] * v + mapInverse[5]]);
    const xs = corners.map((p) => p[0]), ys = corners.map((p) => p[1]);
    return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  }
  const t = station.track;
  if (t.size > 0) {
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (let i = 0; i < t.size; i++) {
      const x = t.xy[2 * i], y = t.xy[2 * i + 1];
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
    return [x0 - 50, y0 - 50, x1 + 50, y1 + 50];
  }
  return [-250, -250, 250, 250];
}

function fitView() {
  const [x0, y0, x1, y1] = mapBounds();
  view.cx = (x0 + x1) / 2; view.cy = (y0 + y1) / 2;
  view.scale = Math.min(view.width / (x1 - x0), view.height / (y1 - y0));
  view.fitted = true;
  markAll();
}

function loadMap(map) {
  station.state.map = map;
  mapImage = null; mapInverse = null;
  $("map-note").textContent = map.kind === "none" ? "no map: the track is drawn on a grid" :
    map.kind === "tiles" ? (map.offline ? `offline tiles: ${map.name}` : `online tiles from ${map.name}`) :
    `map: ${map.name}`;
  if (map.kind === "image") {
    mapInverse = invertAffine(map.affine);
    const img = new Image();
    img.onload = () => { mapImage = img; if (!station.state.telemetry) fitView(); markAll(); };
    img.src = map.url;
  }
  tileCache.clear();
  markAll();
}

function drawBase() {
  const ctx = baseCtx;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#2a2f35";
  ctx.fillRect(0, 0, view.width, view.height);
  const m = station.state.map;
  if (m.kind === "image" && mapImage) {
    // screen = V(world), world = A^-1(pixel): one affine for the whole image.
    const [a, b, c, d, e, f] = mapInverse;
    const s = view.scale, ox = view.width / 2 - view.cx * s, oy = view.height / 2 + view.cy * s;
    ctx.imageSmoothingEnabled = view.scale < 2;
    ctx.setTransform(s * a, -s * d, s * b, -s * e, s * c + ox, -s * f + oy);
    ctx.drawImage(mapImage, 0, 0);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
  } else if (m.kind === "tiles") {
    drawTiles(ctx, m);
  } else {
    drawGrid(ctx);
  }
}

function drawGrid(ctx) {
  const stepM = Math.pow(10, Math.ceil(Math.log10(80 / view.scale)));
  const [x0, y1] = toWorld(0, 0), [x1, y0] = toWorld(view.width, view.height);
  ctx.strokeStyle = "#3a4047"; ctx.lineWidth = 1; ctx.beginPath();
  for (let x = Math.floor(x0 / stepM) * stepM; x <= x1; x += stepM) { const [sx] = toScreen(x, 0); ctx.moveTo(sx, 0); ctx.lineTo(sx, view.height); }
  for (let y = Math.floor(y0 / stepM) * stepM; y <= y1; y += stepM) { const [, sy] = toScreen(0, y); ctx.moveTo(0, sy); ctx.lineTo(view.width, sy); }
  ctx.stroke();
  ctx.fillStyle = "#889"; ctx.fillText(`grid ${stepM} m`, 8, 14);
}

// Tiles (online from a configured tile URL, or offline from the station's own /tiles): local
// tangent plane around the origin -> WGS84 -> Web Mercator tile pixels. Offline tiles exist
// only at their zooms: the nearest one is drawn, scaled.
const tileCache = new Map();
const EARTH_RADIUS_M = 6378137;
function drawTiles(ctx, m) {
  const lat0 = m.origin_lat_deg * Math.PI / 180;
  const metresPerDegLat = Math.PI * EARTH_RADIUS_M / 180, metresPerDegLon = metresPerDegLat * Math.cos(lat0);
  const zBest = Math.round(Math.log2(view.scale * 2 * Math.PI * EARTH_RADIUS_M * Math.cos(lat0) / 256));
  const z = Math.max(m.min_zoom ?? 0, Math.min(m.max_zoom ?? 19, zBest));
  const n = Math.pow(2, z);
  const tileOf = (x, y) => {
    const lat = m.origin_lat_deg + y / metresPerDegLat, lon = m.origin_lon_deg + x / metresPerDegLon;
    const r = lat * Math.PI / 180;
    return [(lon + 180) / 360 * n, (1 - Math.log(Math.tan(r) + 1 / Math.cos(r)) / Math.PI) / 2 * n];
  };
  const worldOf = (tx, ty) => {
    const lon = tx / n * 360 - 180, lat = Math.atan(Math.sinh(Math.PI * (1 - 2 * ty / n))) * 180 / Math.PI;
    return [(lon - m.origin_lon_deg) * metresPerDegLon, (lat - m.origin_lat_deg) * metresPerDegLat];
  };
  const [wx0, wy1] = toWorld(0, 0), [wx1, wy0] = toWorld(view.width, view.height);
  const [tx0, ty0] = tileOf(wx0, wy1), [tx1, ty1] = tileOf(wx1, wy0);
  if ((Math.floor(tx1) - Math.floor(tx0) + 1) * (Math.floor(ty1) - Math.floor(ty0) + 1) > 1024) {
    drawGrid(ctx); // zoomed far out of the offline tiles' zooms: not thousands of tiny tiles
    return;
  }
  for (let tx = Math.floor(tx0); tx <= Math.floor(tx1); tx++) {
    for (let ty = Math.floor(ty0); ty <= Math.floor(ty1); ty++) {
      if (tx < 0 || ty < 0 || tx >= n || ty >= n) continue;
      const key = `${z}/${tx}/${ty}`;
      let img = tileCache.get(key);
      if (!img) {
        img = new Image();
        img.onload = () => { dirty.base = true; };
        img.src = m.tile_url.replace("{z}", z).replace("{x}", tx).replace("{y}", ty);
        tileCache.set(key, img);
      }
      if (!img.complete || !img.naturalWidth) continue;
      const [sx0, sy0] = toScreen(...worldOf(tx, ty)), [sx1, sy1] = toScreen(...worldOf(tx + 1, ty + 1));
      ctx.drawImage(img, sx0, sy0, sx1 - sx0, sy1 - sy0);
    }
  }
}

// The track: redrawn whole when the view changes, otherwise only its new points are appended.
// Points closer than 1 px on screen to the last drawn one are skipped (decimation at any zoom).
function drawTrack(full) {
  const ctx = trackCtx, t = station.track;
  if (full) { ctx.clearRect(0, 0, view.width, view.height); trackDrawn = 0; drawRoute(ctx); }
  if (t.size === 0 || trackDrawn >= t.size) return;
  ctx.strokeStyle = "#ff4fd8"; ctx.lineWidth = 2; ctx.lineJoin = "round";
  ctx.beginPath();
  let start = Math.max(0, trackDrawn - 1);
  let [lx, ly] = toScreen(t.xy[2 * start], t.xy[2 * start + 1]);
  ctx.moveTo(lx, ly);
  for (let i = start + 1; i < t.size; i++) {
    const [sx, sy] = toScreen(t.xy[2 * i], t.xy[2 * i + 1]);
    if (Math.abs(sx - lx) < 1 && Math.abs(sy - ly) < 1 && i < t.size - 1) continue;
    ctx.lineTo(sx, sy); lx = sx; ly = sy;
  }
  ctx.stroke();
  trackDrawn = t.size;
}

// The planned route, under the track: a wide translucent band from start (a ring) to end (a bar).
function drawRoute(ctx) {
  const route = station.state.route;
  station.overlay.route = null;
  $("map-track").dataset.routePoints = route ? String(route.line.length) : "0";
  if (!route || route.line.length < 2) return;
  ctx.strokeStyle = "rgba(70, 230, 200, 0.55)"; ctx.lineWidth = 7; ctx.lineJoin = ctx.lineCap = "round";
  ctx.beginPath();
  route.line.forEach(([x, y], i) => { const [sx, sy] = toScreen(x, y); if (i) ctx.lineTo(sx, sy); else ctx.moveTo(sx, sy); });
  ctx.stroke();
  const [x0, y0] = toScreen(...route.line[0]), [x1, y1] = toScreen(...route.line[route.line.length - 1]);
  ctx.beginPath(); ctx.arc(x0, y0, 7, 0, 2 * Math.PI); ctx.lineWidth = 3; ctx.strokeStyle = "#46e6c8"; ctx.stroke();
  ctx.fillStyle = "#46e6c8"; ctx.fillRect(x1 - 7, y1 - 3, 14, 6);
  ctx.lineCap = "butt";
  station.overlay.route = { points: route.line.length, start: [x0, y0], end: [x1, y1] };
}

// The route's instruction points: a diamond numbered in flying order, its branch's heading as an arrow,
// teal while pending, then in the marker colours of what became of it (active, done, missed).
const ROUTE_STATUS_COLOUR = { pending: "#46e6c8", active: "#fff34a", done: "#5fd35f", missed: "#ff7a6a" };

function drawRouteInstructions(ctx) {
  const route = station.state.route, drawn = [], statuses = [];
  if (route) {
    route.instructions.forEach((ins, i) => {
      const [sx, sy] = toScreen(ins.x_m, ins.y_m);
      const status = ins.status || "pending", colour = ROUTE_STATUS_COLOUR[status] || ROUTE_STATUS_COLOUR.pending;
      if (ins.yaw_deg !== null) drawArrow(ctx, sx, sy, ins.yaw_deg * Math.PI / 180, 30, colour);
      ctx.beginPath(); ctx.moveTo(sx, sy - 11); ctx.lineTo(sx + 11, sy); ctx.lineTo(sx, sy + 11); ctx.lineTo(sx - 11, sy);
      ctx.closePath(); ctx.fillStyle = "#10332d"; ctx.fill(); ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.stroke();
      ctx.fillStyle = colour; ctx.font = "bold 11px system-ui"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(status === "done" ? "\u2713" : status === "missed" ? "\u2717" : String(i + 1), sx, sy + 0.5);
      ctx.textAlign = "left"; ctx.lineWidth = 3; ctx.strokeStyle = "#10332d";
      const text = status === "pending" ? ins.label : `${ins.label} (${status})`;
      ctx.strokeText(text, sx + 14, sy + 12); ctx.fillText(text, sx + 14, sy + 12);
      drawn.push([sx, sy]);
      statuses.push(status);
    });
  }
  $("map-overlay").dataset.routeInstructions = String(drawn.length);
  $("map-overlay").dataset.routeStatus = statuses.join(" ");
  return drawn;
}

function appendTrack(x, y) {
  const t = station.track;
  if (2 * t.size + 2 > t.xy.length) { const grown = new Float64Array(t.xy.length * 2); grown.set(t.xy); t.xy = grown; }
  t.xy[2 * t.size] = x; t.xy[2 * t.size + 1] = y; t.size++;
}

function setTrack(points) {
  station.track = { xy: new Float64Array(2 * Math.max(4096, 2 * points.length)), size: 0 };
  for (const [x, y] of points) appendTrack(x, y);
  dirty.track = true;
}

const KIND_GLYPH = { left: "L", straight: "S", right: "R", heading: "H" };
const STATUS_COLOUR = { pending: "#ffd24a", active: "#fff34a", done: "#5fd35f", missed: "#ff7a6a" };

function drawOverlay() {
  const ctx = overlayCtx;
  ctx.clearRect(0, 0, view.width, view.height);
  const tel = station.state.telemetry;
  station.overlay.routeInstructions = drawRouteInstructions(ctx);
  for (const ins of station.state.instructions) {
    const [sx, sy] = toScreen(ins.x_m, ins.y_m);
    const colour = STATUS_COLOUR[ins.status] || "#ffd24a";
    ctx.beginPath(); ctx.arc(sx, sy, Math.max(3, ins.radius_m * view.scale), 0, 2 * Math.PI);
    ctx.fillStyle = "rgba(255, 210, 74, 0.10)"; ctx.fill();
    ctx.setLineDash([5, 4]); ctx.strokeStyle = colour; ctx.lineWidth = 1.5; ctx.stroke(); ctx.setLineDash([]);
    // The heading arrow: an absolute yaw, or for a turn the way relative to the drone now.
    let yaw = null;
    if (ins.kind === "heading") yaw = ins.yaw_deg * Math.PI / 180;
    else if (tel) yaw = tel.yaw_rad + { left: Math.PI / 2, straight: 0, right: -Math.PI / 2 }[ins.kind];
    if (yaw !== null) drawArrow(ctx, sx, sy, yaw, 26, colour);
    ctx.beginPath(); ctx.arc(sx, sy, 9, 0, 2 * Math.PI);
    ctx.fillStyle = "#222"; ctx.fill(); ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.stroke();
    ctx.fillStyle = colour; ctx.font = "bold 11px system-ui"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText(KIND_GLYPH[ins.kind], sx, sy + 0.5);
    ctx.textAlign = "left"; ctx.fillText(`#${ins.id}`, sx + 12, sy - 10);
  }
  if (tel) {
    const [sx, sy] = toScreen(tel.x_m, tel.y_m);
    ctx.beginPath(); ctx.arc(sx, sy, Math.max(4, tel.uncertainty_m * view.scale), 0, 2 * Math.PI);
    ctx.fillStyle = "rgba(80, 170, 255, 0.18)"; ctx.fill(); ctx.strokeStyle = "#5ab0ff"; ctx.lineWidth = 1; ctx.stroke();
    drawArrow(ctx, sx, sy, tel.yaw_rad, 30, "#5ab0ff");
    ctx.save(); ctx.translate(sx, sy); ctx.rotate(-tel.yaw_rad);
    ctx.beginPath(); ctx.moveTo(11, 0); ctx.lineTo(-7, 7); ctx.lineTo(-3, 0); ctx.lineTo(-7, -7); ctx.closePath();
    ctx.fillStyle = "#fff"; ctx.fill(); ctx.strokeStyle = "#0a3d7a"; ctx.lineWidth = 1.5; ctx.stroke();
    ctx.restore();
  }
  station.overlay.home = drawHome(ctx);
  station.overlay.scaleBar = drawScaleBar(ctx);
  drawNorthArrow(ctx);
}

// Home: where the flight's track starts (the take-off point), an "H" in a square.
function drawHome(ctx) {
  if (!station.track.size) return null;
  const [sx, sy] = toScreen(station.track.xy[0], station.track.xy[1]);
  ctx.fillStyle = "#1b2a1b"; ctx.strokeStyle = "#7fe07f"; ctx.lineWidth = 2;
  ctx.fillRect(sx - 8, sy - 8, 16, 16); ctx.strokeRect(sx - 8, sy - 8, 16, 16);
  ctx.fillStyle = "#7fe07f"; ctx.font = "bold 11px system-ui"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
  ctx.fillText("H", sx, sy + 0.5);
  return [sx, sy];
}

// Scale bar, bottom right: the 1-2-5 length [m] nearest 100 px at the current zoom.
function drawScaleBar(ctx) {
  const target = 100 / view.scale, power = Math.pow(10, Math.floor(Math.log10(target)));
  const metres = [1, 2, 5, 10].map((k) => k * power).reduce((a, b) => Math.abs(b - target) < Math.abs(a - target) ? b : a);
  const px = metres * view.scale, x1 = view.width - 14, x0 = x1 - px, y = view.height - 14;
  ctx.strokeStyle = "#eee"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(x0, y - 5); ctx.lineTo(x0, y); ctx.lineTo(x1, y); ctx.lineTo(x1, y - 5); ctx.stroke();
  ctx.fillStyle = "#eee"; ctx.font = "11px system-ui"; ctx.textAlign = "center"; ctx.textBaseline = "bottom";
  ctx.fillText(metres >= 1000 ? `${metres / 1000} km` : `${metres} m`, (x0 + x1) / 2, y - 4);
  return { metres, px };
}

// North arrow, top right (world y is north, up on the screen: the map is never rotated).
function drawNorthArrow(ctx) {
  const x = view.width - 22, y = 30;
  ctx.fillStyle = "#eee"; ctx.beginPath(); ctx.moveTo(x, y - 14); ctx.lineTo(x + 7, y + 6); ctx.lineTo(x, y + 2);
  ctx.lineTo(x - 7, y + 6); ctx.closePath(); ctx.fill();
  ctx.font = "bold 11px system-ui"; ctx.textAlign = "center"; ctx.textBaseline = "top"; ctx.fillText("N", x, y + 8);
}

function drawArrow(ctx, sx, sy, yaw, length, colour) {
  const ex = sx + length * Math.cos(yaw), ey = sy - length * Math.sin(yaw);
  ctx.strokeStyle = colour; ctx.lineWidth = 2.5;
  ctx.beginPath(); ctx.moveTo(sx, sy); ctx.lineTo(ex, ey); ctx.stroke();
  const back = yaw + Math.PI;
  ctx.beginPath(); ctx.moveTo(ex, ey);
  ctx.lineTo(ex + 8 * Math.cos(back + 0.45), ey - 8 * Math.sin(back + 0.45));
  ctx.lineTo(ex + 8 * Math.cos(back - 0.45), ey - 8 * Math.sin(back - 0.45));
  ctx.closePath(); ctx.fillStyle = colour; ctx.fill();
}

// ---- charts (self-drawn): chosen direction and translation, both in [-1, 1], last 60 s ----
function drawChart(canvas, column, colour, title) {
  const ctx = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  ctx.strokeStyle = "#333"; ctx.beginPath(); ctx.moveTo(0, h / 2); ctx.lineTo(w, h / 2); ctx.stroke();
  ctx.fillStyle = "#9ab"; ctx.font = "11px system-ui"; ctx.fillText(title, 4, 12);
  ctx.fillText("+1", w - 18, 12); ctx.fillText("-1", w - 18, h - 4);
  const hist = station.history;
  if (hist.length < 2) return;
  const tEnd = hist[hist.length - 1][0], tStart = tEnd - CHART_SECONDS;
  ctx.strokeStyle = colour; ctx.lineWidth = 1.5; ctx.beginPath();
  let first = true;
  for (const row of hist) {
    if (row[0] < tStart) continue;
    const x = (row[0] - tStart) / CHART_SECONDS * w, y = h / 2 - row[column] * (h / 2 - 3);
    if (first) { ctx.moveTo(x, y); first = false; } else ctx.lineTo(x, y);
  }
  ctx.stroke();
  const last = hist[hist.length - 1][column];
  ctx.fillStyle = colour; ctx.fillText(last.toFixed(2), 4, h - 4);
  drawScores(ctx, w, h, column - 1);
}

// The simulator's score of the true pose (0..1), right-aligned with the newest prediction.
function drawScores(ctx, w, h, index) {
  const sc = station.scores, steps = CHART_SECONDS * 10;
  if (sc.length < 2) return;
  ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 1; ctx.beginPath();
  const first = Math.max(0, sc.length - steps);
  for (let i = first; i < sc.length; i++) {
    const x = w - (sc.length - 1 - i) / steps * w, y = h / 2 - sc[i][index] * (h / 2 - 3);
    if (i === first) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  }
  ctx.stroke();
  ctx.fillStyle = "#fff"; ctx.fillText(`score ${(100 * sc[sc.length - 1][index]).toFixed(0)} %`, 50, h - 4);
}

// ---- one render loop: everything that changed is drawn once per animation frame ----------
function render() {
  if (dirty.base) { drawBase(); dirty.base = false; }
  if (dirty.track) { drawTrack(true); dirty.track = false; } else drawTrack(false);
  if (dirty.overlay) { drawOverlay(); dirty.overlay = false; }
  if (dirty.charts) {
    drawChart($("chart-direction"), 1, "#ffe14a", "chosen direction (+ left); white: direction score");
    drawChart($("chart-translation"), 2, "#4af0ff", "translation (+ road right); white: translation score");
    dirty.charts = false;
  }
  requestAnimationFrame(render);
}

// Input-to-screen latency: from the input event to the start of the frame after the one
// that drew its effect (two animation frames: an upper bound on what the user waits).
function measureInput(event) {
  const t0 = event.timeStamp;
  requestAnimationFrame(() => requestAnimationFrame(() => {
    const ms = performance.now() - t0, lat = station.metrics.inputLatencies;
    lat.push(ms); if (lat.length > 100) lat.shift();
    const sorted = [...lat].sort((a, b) => a - b);
    $("st-input").textContent = `${ms.toFixed(0)} ms (p95 ${sorted[Math.floor(0.95 * (sorted.length - 1))].toFixed(0)} ms)`;
  }));
}

// ---- map interaction ------------------------------------------------------------------------
const overlay = $("map-overlay");
function markerAt(sx, sy) {
  let best = null, bestD = HIT_RADIUS_PX;
  for (const ins of station.state.instructions) {
    const [mx, my] = toScreen(ins.x_m, ins.y_m), d = Math.hypot(mx - sx, my - sy);
    if (d <= bestD) { best = ins; bestD = d; }
  }
  return best;
}
function eventXY(e) { const r = overlay.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; }

overlay.addEventListener("pointerdown", (e) => {
  if (e.button !== 0) return;
  const [sx, sy] = eventXY(e), marker = markerAt(sx, sy);
  overlay.setPointerCapture(e.pointerId);
  drag = { kind: marker ? "marker" : "pan", id: marker && marker.id, startX: sx, startY: sy, moved: false,
           cx: view.cx, cy: view.cy };
  if (marker) selectedId = marker.id;
  measureInput(e);
});
overlay.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const [sx, sy] = eventXY(e);
  if (Math.hypot(sx - drag.startX, sy - drag.startY) > 4) drag.moved = true;
  if (!drag.moved) return;
  if (drag.kind === "pan") {
    view.cx = drag.cx - (sx - drag.startX) / view.scale; view.cy = drag.cy + (sy - drag.startY) / view.scale;
    $("follow").checked = false; markAll();
  } else {
    const ins = station.state.instructions.find((i) => i.id === drag.id);
    if (ins) { [ins.x_m, ins.y_m] = toWorld(sx, sy); dirty.overlay = true; }
  }
  measureInput(e);
});
overlay.addEventListener("pointerup", (e) => {
  if (!drag) return;
  const [sx, sy] = eventXY(e), d = drag; drag = null;
  const [x, y] = toWorld(sx, sy);
  if (d.kind === "marker" && d.moved) send({ type: "instruction_move", id: d.id, x_m: round2(x), y_m: round2(y) });
  else if (d.kind === "pan" && !d.moved) placeInstruction(x, y);
  measureInput(e);
});
overlay.addEventListener("contextmenu", (e) => {
  e.preventDefault();
  const marker = markerAt(...eventXY(e));
  if (marker) send({ type: "instruction_delete", id: marker.id });
});
overlay.addEventListener("wheel", (e) => {
  e.preventDefault();
  const [sx, sy] = eventXY(e), [wx, wy] = toWorld(sx, sy);
  view.scale = Math.min(50, Math.max(0.01, view.scale * Math.exp(-e.deltaY * 0.0015)));
  const [nx, ny] = toWorld(sx, sy);
  view.cx += wx - nx; view.cy += wy - ny;
  markAll(); measureInput(e);
}, { passive: false });
let selectedId = null;
overlay.addEventListener("keydown", (e) => {
  if ((e.key === "Delete" || e.key === "Backspace") && selectedId !== null) send({ type: "instruction_delete", id: selectedId });
});
$("fit").addEventListener("click", (e) => { fitView(); measureInput(e); });
$("follow").addEventListener("change", () => followDrone(true));

function round2(v) { return Math.round(v * 100) / 100; }

function placeInstruction(x, y) {
  const kind = document.querySelector("input[name=place-kind]:checked").value;
  const msg = { type: "instruction_place", kind, x_m: round2(x), y_m: round2(y), radius_m: Number($("place-radius").value) };
  if (kind === "heading") msg.yaw_deg = Number($("place-yaw").value);
  // Shown at once (pending the station's answer), so the click is answered on the next frame.
  station.state.instructions.push({ id: -1, x_m: msg.x_m, y_m: msg.y_m, kind, radius_m: msg.radius_m,
                                    yaw_deg: msg.yaw_deg ?? null, status: "pending", label: "(sending)" });
  dirty.overlay = true;
  send(msg);
}

// Keep the drone in view without redrawing the track every tick: recentre only when the drone
// leaves the middle 60 % of the map.
function followDrone(force) {
  const tel = station.state.telemetry;
  if (!tel || !$("follow").checked) return;
  const [sx, sy] = toScreen(tel.x_m, tel.y_m);
  if (force || sx < 0.2 * view.width || sx > 0.8 * view.width || sy < 0.2 * view.height || sy > 0.8 * view.height) {
    view.cx = tel.x_m; view.cy = tel.y_m; markAll();
  }
}

// ---- controls -------------------------------------------------------------------------------
for (const b of document.querySelectorAll("[data-button]")) {
  b.addEventListener("click", (e) => { send({ type: "button", name: b.dataset.button }); measureInput(e); });
}
$("phrase-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const text = $("phrase").value.trim();
  if (text) send({ type: "phrase", text });
});
$("patrol-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const raw = $("patrol-world").value.trim();
  send({ type: "patrol_start", world: /^\d+$/.test(raw) ? Number(raw) : raw, model: $("patrol-model").value,
         altitude_m: Number($("patrol-altitude").value) });
});
$("patrol-stop").addEventListener("click", () => send({ type: "patrol_stop" }));
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  sessionStorage.setItem("uavpatrol-token", $("token").value);
  reconnectNow();
});

const Recognition = window.SpeechRecognition || window.webkitSpeechRecognition;
if (Recognition) {
  const mic = $("mic");
  mic.hidden = false;
  mic.addEventListener("click", () => {
    const rec = new Recognition();
    rec.lang = "en-US"; rec.interimResults = false; rec.maxAlternatives = 1;
    rec.onresult = (ev) => { const text = ev.results[0][0].transcript; $("phrase").value = text; send({ type: "phrase", text }); };
    rec.onerror = (ev) => showReply(false, `speech recognition: ${ev.error}`);
    rec.onend = () => { mic.textContent = "speak"; };
    mic.textContent = "listening...";
    rec.start();
  });
}

function showReply(ok, text) { const r = $("reply"); r.textContent = text; r.className = ok ? "" : "refused"; }

// ---- the station's messages ------------------------------------------------------------------
const handlers = {
  hello(m) {
    station.state.authorised = m.authorised; station.state.tokenRequired = m.token_required;
    station.state.options = m.options;
    document.body.classList.toggle("readonly", !m.authorised);
    $("token-form").hidden = m.authorised;
    fillOptions(m.options);
    loadMap(m.map);
    handlers.reset(m);
    station.metrics.connects++;
    backoffMs = BACKOFF_MIN_MS;
    setPill("station-link", "ok", m.authorised ? "station: connected" : "station: watching (token needed to steer)");
  },
  reset(m) {
    view.onDrone = false;
    setTrack(m.track || []);
    station.history = m.history || [];
    station.scores = m.scores || [];
    showMeanScores(m.mean_scores);
    station.state.warnings = [];
    $("warnings").textContent = "";
    $("pinned").textContent = "";
    for (const w of m.warnings || []) handlers.warning(w);
    station.state.instructions = m.instructions || [];
    renderInstructionList();
    handlers.session(m.session || {});
    if (m.telemetry) handlers.telemetry(m.telemetry, true); else station.state.telemetry = null;
    if (m.prediction) handlers.prediction(m.prediction);
    if (m.command) handlers.command(m.command);
    if (m.status) handlers.status(m.status);
    if (m.map) loadMap(m.map);
    if (!station.state.telemetry) fitView();
    markAll(); dirty.charts = true;
  },
  telemetry(m, fromSnapshot) {
    station.state.telemetry = m;
    if (!fromSnapshot) station.heard.telemetryMs = performance.now();
    if (!fromSnapshot) appendTrack(m.x_m, m.y_m);
    if (!view.onDrone && $("follow").checked) {
      // a flight begins: close enough to see the roads, the zones and the track
      view.onDrone = true;
      view.scale = Math.max(view.scale, Math.min(view.width, view.height) / FLIGHT_VIEW_M);
      followDrone(true);
    }
    followDrone(false);
    dirty.overlay = true;
    $("st-speed").textContent = `${m.ground_speed_mps.toFixed(1)} m/s (fwd ${m.forward_mps.toFixed(1)}, right ${m.right_mps.toFixed(1)})`;
    $("st-altitude").textContent = `${m.altitude_m.toFixed(1)} m`;
    $("st-battery").textContent = `${m.battery_percent.toFixed(0)} %`;
    setPill("v-battery", m.battery_percent < 20 ? "bad" : m.battery_percent < 35 ? "warn" : "", `battery ${m.battery_percent.toFixed(0)} %`);
    setPill("v-gps", m.lat_deg == null ? "warn" : "", m.lat_deg == null ? "GPS: no fix" : `GPS ${m.lat_deg.toFixed(5)}, ${m.lon_deg.toFixed(5)}`);
    setPill("v-altitude", "", `alt ${m.altitude_m.toFixed(1)} m`);
    setPill("v-speed", "", `speed ${m.ground_speed_mps.toFixed(1)} m/s`);
    $("st-fps").textContent = `${m.frame_rate_hz.toFixed(1)} Hz at the drone link`;
    $("st-latency").textContent = m.control_latency_ms == null ? "-" : `${m.control_latency_ms.toFixed(0)} ms frame to command`;
    setPill("drone-link", { ok: "ok", late: "warn", lost: "bad", none: "" }[m.link], `drone: ${m.link}` +
      (m.link === "ok" ? "" : ` (${m.link_age_s.toFixed(1)} s)`));
    if (m.mode) setPill("mode", "", `mode: ${m.mode}`);
  },
  prediction(m) {
    station.state.prediction = m;
    dirty.charts = true;
  },
  command(m) {
    station.state.command = m;
    if (m.chart) {   // the direction the controller chose for the latest prediction
      station.history.push(m.chart);
      while (station.history.length > 1 && station.history[0][0] < m.chart[0] - CHART_SECONDS) station.history.shift();
      dirty.charts = true;
    }
    $("command").textContent = `command (${m.source}): forward ${m.forward_mps.toFixed(1)} m/s, ` +
      `right ${m.right_mps.toFixed(1)} m/s, yaw rate ${(m.yaw_rate_rps * 180 / Math.PI).toFixed(0)} deg/s`;
  },
  status(m) {
    station.state.status = m;
    $("st-state").textContent = m.state + (m.controller_state ? ` / ${m.controller_state}` : "");
    $("st-instruction").textContent = m.instruction || "none";
  },
  warning(m) {
    // A repeat of the newest line's fault (same kind and severity) folds into it with a
    // count; failsafes are pinned above the list and never scrolled away.
    station.state.warnings.push(m);
    const text = `${m.time_s.toFixed(1)} s ${m.fault}${m.detail ? ": " + m.detail : ""}`;
    const pinned = m.fault.startsWith("failsafe_") && m.severity !== "info";
    const list = pinned ? $("pinned") : $("warnings"), newest = list.firstElementChild;
    if (!pinned && newest && newest.dataset.fault === m.fault && newest.dataset.severity === m.severity) {
      newest.dataset.count = String(Number(newest.dataset.count) + 1);
      newest.textContent = `${text} (\u00d7${newest.dataset.count})`;
      return;
    }
    const li = document.createElement("li");
    li.className = m.severity;
    Object.assign(li.dataset, { fault: m.fault, severity: m.severity, count: "1" });
    li.textContent = text;
    list.prepend(li);
    while (!pinned && list.children.length > 50) list.lastChild.remove();
  },
  instructions(m) { station.state.instructions = m.instructions; renderInstructionList(); dirty.overlay = true; },
  session(m) {
    station.state.session = m;
    if (m.running || m.route) { station.state.route = m.route || null; dirty.track = dirty.overlay = true; }
    $("session").textContent = m.running ? `running: ${m.title || ""}` : m.external ? "following an external flight" :
      m.title ? `finished: ${m.title}` : "no patrol running";
    $("patrol-start").disabled = !!m.running || !station.state.options.can_start_patrol;
    $("patrol-stop").disabled = !m.running;
    if (m.map) loadMap(m.map);
  },
  map(m) { loadMap(m.map); },
  scores(m) {
    station.scores.push(...m.values);
    if (station.scores.length > CHART_SECONDS * 10) station.scores.splice(0, station.scores.length - CHART_SECONDS * 10);
    showMeanScores(m.mean);
    dirty.charts = true;
  },
  reply(m) { showReply(m.ok, m.message); },
  error(m) { showReply(false, `refused by the station: ${m.message}`); },
  pong(m) {
    const rtt = performance.now() - m.t_ms, r = station.metrics.rtts;
    r.push(rtt); if (r.length > 20) r.shift();
    $("st-rtt").textContent = `${rtt.toFixed(0)} ms`;
  },
};

function showMeanScores(mean) {
  $("st-scores").textContent = mean ? `direction ${(100 * mean[0]).toFixed(1)} %, translation ${(100 * mean[1]).toFixed(1)} %` : "-";
}

function fillOptions(options) {
  const select = $("patrol-model"), keep = select.value;
  select.textContent = "";
  for (const name of options.models || []) { const o = document.createElement("option"); o.value = o.textContent = name; select.append(o); }
  if ((options.models || []).includes(keep)) select.value = keep;
  const list = $("world-options"); list.textContent = "";
  for (const w of options.worlds || []) { const o = document.createElement("option"); o.value = String(w); list.append(o); }
  if ((options.worlds || []).length && !$("patrol-world").dataset.touched) $("patrol-world").value = String(options.worlds[0]);
}
$("patrol-world").addEventListener("input", (e) => { e.target.dataset.touched = "1"; });

function renderInstructionList() {
  const list = $("instructions");
  list.textContent = "";
  for (const ins of station.state.instructions) {
    const li = document.createElement("li");
    li.className = ins.status;
    li.dataset.id = ins.id;
    const text = document.createElement("span");
    text.textContent = `${ins.label} at (${ins.x_m.toFixed(0)}, ${ins.y_m.toFixed(0)}) m, zone ${ins.radius_m} m: ${ins.status}`;
    const del = document.createElement("button");
    del.type = "button"; del.textContent = "\u00d7"; del.title = "delete";
    del.addEventListener("click", () => send({ type: "instruction_delete", id: ins.id }));
    li.append(text, del);
    list.append(li);
  }
}

function setPill(id, cls, text) { const el = $(id); el.className = "pill " + cls; el.textContent = text; }

// Values age out: a drone that stopped reporting (a finished or dead flight) shows link
// "none" and grey values, a camera that stopped shows "no video", never a frozen "ok".
function ageOut() {
  const now = performance.now(), heard = station.heard;
  const silent = heard.telemetryMs === null || now - heard.telemetryMs > TELEMETRY_STALE_MS;
  document.body.classList.toggle("drone-silent", silent);
  if (silent && station.state.telemetry) {
    const age = heard.telemetryMs === null ? "" : ` (no telemetry for ${((now - heard.telemetryMs) / 1000).toFixed(0)} s)`;
    setPill("drone-link", "", `drone: none${age}`);
  }
  const canvas = $("camera");
  if ((heard.frameMs === null || now - heard.frameMs > VIDEO_STALE_MS) && !canvas.classList.contains("stale")) {
    canvas.classList.add("stale");
    const ctx = canvas.getContext("2d");
    ctx.fillStyle = "rgba(20, 24, 28, 0.75)"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#ccc"; ctx.font = "20px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText("no video", canvas.width / 2, canvas.height / 2);
    $("camera-fps").textContent = "no video";
  }
}
setInterval(ageOut, 250);

// Camera frames: binary messages = 16-byte header ("UPF1", index u32, sim time f64) + JPEG.
let decoding = false, pendingFrame = null;
function onFrame(buffer) {
  if (decoding) { pendingFrame = buffer; return; }   // keep only the newest while one decodes
  decoding = true;
  createImageBitmap(new Blob([new Uint8Array(buffer, 16)], { type: "image/jpeg" })).then((bitmap) => {
    const canvas = $("camera"), ctx = canvas.getContext("2d");
    ctx.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    bitmap.close();
    station.heard.frameMs = performance.now();
    canvas.classList.remove("stale");
    const now = performance.now(), times = station.metrics.frameTimes;
    times.push(now); while (times.length && times[0] < now - 2000) times.shift();
    station.metrics.frames++;
    station.metrics.lastFrameIndex = new DataView(buffer).getUint32(4);
    $("camera-fps").textContent = `${times.length > 1 ? ((times.length - 1) / ((now - times[0]) / 1000)).toFixed(1) : "0.0"} fps`;
  }).catch(() => {}).finally(() => {
    decoding = false;
    if (pendingFrame) { const next = pendingFrame; pendingFrame = null; onFrame(next); }
  });
}

// ---- the WebSocket: reconnects by itself with exponential backoff, resyncs on hello ------------
let backoffMs = BACKOFF_MIN_MS, reconnectTimer = null, pingTimer = null;

function tokenFromPage() {
  const m = /(?:^|[#&])token=([^&]+)/.exec(location.hash);
  if (m) { sessionStorage.setItem("uavpatrol-token", decodeURIComponent(m[1])); history.replaceState(null, "", location.pathname); }
  return sessionStorage.getItem("uavpatrol-token") || undefined;
}

function connect() {
  clearTimeout(reconnectTimer);
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  station.ws = ws;
  ws.onopen = () => {
    const hello = { type: "hello", v: PROTOCOL_VERSION }, token = tokenFromPage();
    if (token) hello.token = token;
    ws.send(JSON.stringify(hello));
    pingTimer = setInterval(() => send({ type: "ping", t_ms: performance.now() }, true), 1000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data !== "string") { onFrame(ev.data); return; }
    const m = JSON.parse(ev.data);
    if (m.v !== PROTOCOL_VERSION) { showReply(false, `the station speaks protocol ${m.v}, this page ${PROTOCOL_VERSION}: reload`); return; }
    const h = handlers[m.type];
    if (h) h(m);
  };
  ws.onclose = (ev) => {
    clearInterval(pingTimer);
    if (station.ws !== ws) return;
    station.ws = null;
    if (ev.code === CLOSE_UNAUTHORISED || ev.code === CLOSE_FORBIDDEN) {
      sessionStorage.removeItem("uavpatrol-token");
      $("token-form").hidden = false;
      setPill("station-link", "bad", `station: ${ev.reason || "token needed"}`);
      showReply(false, `${ev.reason || "refused"}: enter the station token`);
      station.state.authorised = false;
      // Reconnect read-only so the page keeps showing the flight.
    } else {
      setPill("station-link", "bad", `station: reconnecting in ${(backoffMs / 1000).toFixed(1)} s`);
    }
    reconnectTimer = setTimeout(connect, backoffMs * (0.8 + 0.4 * Math.random()));
    backoffMs = Math.min(BACKOFF_MAX_MS, backoffMs * 2);
  };
}

function reconnectNow() {
  backoffMs = BACKOFF_MIN_MS;
  if (station.ws) { const ws = station.ws; station.ws = null; ws.close(); }
  connect();
}

function send(msg, quiet) {
  const ws = station.ws;
  if (!ws || ws.readyState !== WebSocket.OPEN) { if (!quiet) showReply(false, "not connected to the station; retrying"); return false; }
  if (CONTROL_TYPES.has(msg.type) && station.state.tokenRequired && !station.state.authorised) {
    showReply(false, "control needs the station token: enter it above");
    $("token-form").hidden = false;
    return false;
  }
  ws.send(JSON.stringify(msg));
  return true;
}

window.addEventListener("resize", resize);
resize();
requestAnimationFrame(render);
connect();
