// uuvplan mission viewer: plain JS on a <canvas>, data inlined as JSON (no network).
// Frame: local metres, x east, y north; time in seconds since mission start.
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("mission-data").textContent);
  const canvas = document.getElementById("map");
  const ctx = canvas.getContext("2d");
  const slider = document.getElementById("slider");
  const playBtn = document.getElementById("play");
  const clock = document.getElementById("clock");
  const tip = document.getElementById("tip");
  const nowTable = document.getElementById("now");
  const F = D.frames;
  const nFrames = F.t.length;
  slider.max = String(nFrames - 1);
  document.getElementById("summary").textContent = D.summary;
  if (D.place || D.geo) {
    const a = D.geo ? D.geo.anchor : null;
    const origin = a ? "origin " + Math.abs(a.lat).toFixed(3) + "°" + (a.lat >= 0 ? "N" : "S") + " " +
      Math.abs(a.lon).toFixed(3) + "°" + (a.lon >= 0 ? "E" : "W") : "";
    document.getElementById("place").textContent = [D.place, origin].filter((v) => v).join(", ");
  }

  // -- world to canvas ---------------------------------------------------------
  // The map fills the window beside the side panel; margins hold the metre axes (left,
  // bottom) and the lon/lat ticks (top, right).  layout() recomputes on every resize.
  const depthCanvas = document.getElementById("depth");
  const dctx = depthCanvas.getContext("2d");
  const [xmin, ymin, xmax, ymax] = D.bounds;
  const M = { l: 60, r: D.geo ? 74 : 14, t: D.geo ? 30 : 12, b: 40 };
  let scale = 1, ox = M.l, oy = M.t;
  const px = (x) => ox + (x - xmin) * scale;
  const py = (y) => oy + (ymax - y) * scale;

  function layout() {
    const side = document.getElementById("side");
    const col = document.getElementById("mapcol");
    const top = canvas.getBoundingClientRect().top;
    const availW = Math.max(320, col.clientWidth || (window.innerWidth - side.offsetWidth - 40));
    const availH = Math.max(320, window.innerHeight - top - depthCanvas.height - 16);
    scale = Math.min((availW - M.l - M.r) / (xmax - xmin), (availH - M.t - M.b) / (ymax - ymin));
    scale = Math.max(scale, 1e-9);
    canvas.width = Math.round(M.l + M.r + (xmax - xmin) * scale);
    canvas.height = Math.round(M.t + M.b + (ymax - ymin) * scale);
    depthCanvas.width = canvas.width;
    ox = M.l; oy = M.t;
  }

  // A 1/2/5 x 10^k step giving about n ticks over span; niceFloor: the largest such value <= v.
  function niceStep(span, n) {
    const raw = span / n, k = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 5]) if (m * k >= raw * 0.999) return m * k;
    return 10 * k;
  }
  function niceFloor(v) {
    const k = Math.pow(10, Math.floor(Math.log10(v)));
    let best = k;
    for (const m of [1, 2, 5]) if (m * k <= v * 1.000001) best = m * k;
    return best;
  }
  function fmtLength(m) { return m >= 1000 ? (m / 1000) + " km" : m + " m"; }

  let land = null;
  if (D.land) {
    land = new Image();
    land.onload = () => draw(current);
    land.src = D.land.png;
  }

  function fmtTime(t) {
    const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), s = Math.floor(t % 60);
    return (h ? h + " h " : "") + m + " min " + s + " s";
  }

  function polyline(pts, style, width, dash, alpha) {
    if (!pts || pts.length < 2) return;
    ctx.save();
    ctx.globalAlpha = alpha;
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.setLineDash(dash);
    ctx.beginPath();
    ctx.moveTo(px(pts[0][0]), py(pts[0][1]));
    for (let i = 1; i < pts.length; i++) ctx.lineTo(px(pts[i][0]), py(pts[i][1]));
    ctx.stroke();
    ctx.restore();
  }

  function circle(x, y, r, fill, stroke, alpha, width) {
    ctx.save();
    ctx.globalAlpha = alpha;
    ctx.beginPath();
    ctx.arc(px(x), py(y), Math.max(r * scale, 1), 0, 2 * Math.PI);
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = width || 1; ctx.stroke(); }
    ctx.restore();
  }

  // Status of station i at frame k: visited / alive / dead, drifting.
  function stationStatus(i, k) {
    const t = F.t[k];
    const st = D.stations;
    const visited = st.visit_time[i] !== null && st.visit_time[i] <= t + 1e-9;
    const alive = F.alive[k][i] === 1;
    return { visited: visited, alive: alive, drifting: st.drifting[i] };
  }

  function trailUntil(t) {
    const tr = D.trajectory;
    const out = [];
    for (let i = 0; i < tr.t.length && tr.t[i] <= t; i++) out.push(tr.xy[i]);
    out.push(F.vehicle[current]);
    return out;
  }

  // The track a closed-loop flight flew (uuvplan fly), up to time t.
  function flownUntil(t) {
    const fl = D.flown, out = [];
    for (let i = 0; i < fl.t.length && fl.t[i] <= t; i++) out.push(fl.xy[i]);
    return out;
  }

  // A global route's vertices in frame k: node -1 is where the vehicle was when the
  // plan was made (a re-plan from mid-leg), other nodes are stations where they are now.
  function routePoints(g, pos) {
    const out = [];
    for (const s of g.route) {
      const p = s < 0 ? g.origin : pos[s];
      if (p) out.push(p);
    }
    return out;
  }

  // 1-based station labels of a route; "v" for the vehicle's position (as Table I).
  function routeLabel(route) {
    return route.map((s) => (s < 0 ? "v" : String(s + 1))).join("-");
  }

  // A label beside a marker at pixel (x, y), offset (dx, dy) to the upper right; mirrored to
  // the other side where it would leave the map, so no label is cut at an edge.
  function labelInside(text, x, y, dx, dy) {
    const w = ctx.measureText(text).width, h = 11;
    let lx = x + dx, ly = y + dy;
    if (lx + w > px(xmax) - 1) lx = x - Math.abs(dx) - w;
    if (lx < px(xmin) + 1) lx = px(xmin) + 1;
    if (ly - h < py(ymax) + 1) ly = y + Math.abs(dy) + h;
    if (ly > py(ymin) - 1) ly = y - Math.abs(dy);
    ctx.save(); ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
    ctx.fillText(text, lx, ly);
    ctx.restore();
  }

  // start (green star) and goal (red square), where those stations are in the frame shown
  function startGoal(pos) {
    const st = D.stations;
    const g = pos[st.goal], s0 = pos[st.start];
    if (s0) {
      ctx.save();
      ctx.beginPath();
      for (let i = 0; i < 10; i++) {
        const r = i % 2 ? 4 : 10, a = -Math.PI / 2 + i * Math.PI / 5;
        const x = px(s0[0]) + r * Math.cos(a), y = py(s0[1]) + r * Math.sin(a);
        if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      }
      ctx.closePath();
      ctx.fillStyle = "#2ca02c"; ctx.fill(); ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.stroke();
      ctx.restore();
    }
    if (g) {
      ctx.save();
      ctx.fillStyle = "#d62728"; ctx.strokeStyle = "#000"; ctx.lineWidth = 1.2;
      ctx.fillRect(px(g[0]) - 7, py(g[1]) - 7, 14, 14);
      ctx.strokeRect(px(g[0]) - 7, py(g[1]) - 7, 14, 14);
      ctx.font = "bold 11px sans-serif"; ctx.fillStyle = "#d62728";
      labelInside("goal", px(g[0]), py(g[1]), 9, 14);
      ctx.restore();
      state.goal = [px(g[0]), py(g[1])];
    }
  }

  // Metre ticks on the left and bottom edges; lon/lat ticks (from Python, pyproj) on the top
  // and right edges.  Returns how many of each were drawn.
  function axes() {
    const n = { x: 0, y: 0, lon: 0, lat: 0 };
    ctx.save();
    ctx.fillStyle = "#222"; ctx.strokeStyle = "#666"; ctx.lineWidth = 1; ctx.font = "11px sans-serif";
    const step = niceStep(Math.max(xmax - xmin, ymax - ymin), 5);
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    for (let v = Math.ceil(xmin / step) * step; v <= xmax + 1e-9; v += step) {
      ctx.beginPath(); ctx.moveTo(px(v), py(ymin)); ctx.lineTo(px(v), py(ymin) + 5); ctx.stroke();
      ctx.fillText(String(Math.round(v)), px(v), py(ymin) + 7); n.x++;
    }
    ctx.fillText("x east [m]", px(0.5 * (xmin + xmax)), py(ymin) + 22);
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    for (let v = Math.ceil(ymin / step) * step; v <= ymax + 1e-9; v += step) {
      ctx.beginPath(); ctx.moveTo(px(xmin), py(v)); ctx.lineTo(px(xmin) - 5, py(v)); ctx.stroke();
      ctx.fillText(String(Math.round(v)), px(xmin) - 7, py(v)); n.y++;
    }
    ctx.save();
    ctx.translate(12, py(0.5 * (ymin + ymax))); ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center"; ctx.fillText("y north [m]", 0, 0);
    ctx.restore();
    if (D.geo) {
      ctx.fillStyle = "#444"; ctx.font = "10px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "bottom";
      for (const [x, label] of D.geo.lon) {
        ctx.beginPath(); ctx.moveTo(px(x), py(ymax)); ctx.lineTo(px(x), py(ymax) - 5); ctx.stroke();
        ctx.fillText(label, px(x), py(ymax) - 6); n.lon++;
      }
      ctx.textAlign = "left"; ctx.textBaseline = "middle";
      for (const [y, label] of D.geo.lat) {
        ctx.beginPath(); ctx.moveTo(px(xmax), py(y)); ctx.lineTo(px(xmax) + 5, py(y)); ctx.stroke();
        ctx.fillText(label, px(xmax) + 7, py(y)); n.lat++;
      }
    }
    ctx.restore();
    return n;
  }

  // A scale bar about a fifth of the map wide, lower left inside the map; returns its length [m].
  function scaleBar() {
    const len = niceFloor(0.2 * (xmax - xmin));
    const x0 = px(xmin) + 12, y0 = py(ymin) - 14, w = len * scale;
    ctx.save();
    ctx.globalAlpha = 0.85; ctx.fillStyle = "#fff";
    ctx.fillRect(x0 - 6, y0 - 20, w + 12, 28);
    ctx.globalAlpha = 1; ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x0, y0 - 4); ctx.lineTo(x0, y0); ctx.lineTo(x0 + w, y0); ctx.lineTo(x0 + w, y0 - 4);
    ctx.stroke();
    ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
    ctx.fillText(fmtLength(len), x0 + w / 2, y0 - 7);
    ctx.restore();
    return len;
  }

  // The key of the current arrows: an arrow of a round speed, lower right; returns the speed [m/s].
  function speedKey() {
    if (!D.current || !(D.current.max_speed > 0)) return null;
    const c = D.current, v = niceFloor(c.max_speed);
    const lenPx = v * c.cell * 0.45 / c.max_speed * scale;
    const label = "current " + v + " m/s";
    ctx.save();
    ctx.font = "11px sans-serif";
    const boxW = Math.max(lenPx, ctx.measureText(label).width) + 16;
    const x1 = px(xmax) - 8 - (boxW - 16 + lenPx) / 2, y0 = py(ymin) - 14, x0 = x1 - lenPx;
    ctx.globalAlpha = 0.85; ctx.fillStyle = "#fff";
    ctx.fillRect((x0 + x1) / 2 - boxW / 2, y0 - 22, boxW, 30);
    ctx.globalAlpha = 1; ctx.strokeStyle = "#4a7bb7"; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y0);
    ctx.lineTo(x1 - 4, y0 - 2.5); ctx.moveTo(x1, y0); ctx.lineTo(x1 - 4, y0 + 2.5); ctx.stroke();
    ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
    ctx.fillText(label, (x0 + x1) / 2, y0 - 8);
    ctx.restore();
    return v;
  }

  // Vehicle depth over time (depth down), with the time shown marked; returns the points drawn.
  function drawDepth(k) {
    const tr = D.trajectory, W = depthCanvas.width, H = depthCanvas.height;
    const l = ox, r = ox + (xmax - xmin) * scale, top = 8, bot = H - 22;
    dctx.clearRect(0, 0, W, H);
    dctx.fillStyle = "#fafafa"; dctx.fillRect(0, 0, W, H);
    const zs = tr.z || [];
    if (zs.length < 1) return 0;
    const tEnd = Math.max(F.t[nFrames - 1], 1e-9);
    let zmax = 0;
    for (const z of zs) if (z !== null && z > zmax) zmax = z;
    for (const v of F.vehicle) if (v[2] > zmax) zmax = v[2];
    zmax = zmax > 0 ? niceStep(zmax, 1) * Math.ceil(zmax / niceStep(zmax, 1)) : 1;
    const tx = (t) => l + (t / tEnd) * (r - l), zy = (z) => top + (z / zmax) * (bot - top);
    dctx.strokeStyle = "#666"; dctx.lineWidth = 1; dctx.strokeRect(l, top, r - l, bot - top);
    dctx.fillStyle = "#222"; dctx.font = "10px sans-serif";
    dctx.textAlign = "right"; dctx.textBaseline = "middle";
    dctx.fillText("0", l - 4, top); dctx.fillText(String(zmax), l - 4, bot);
    dctx.save(); dctx.translate(12, (top + bot) / 2); dctx.rotate(-Math.PI / 2);
    dctx.textAlign = "center"; dctx.fillText("depth [m]", 0, 0); dctx.restore();
    dctx.textAlign = "center"; dctx.textBaseline = "top";
    const step = niceStep(tEnd, 6);
    for (let t = 0; t <= tEnd + 1e-9; t += step) dctx.fillText(String(Math.round(t)), tx(t), bot + 3);
    dctx.textAlign = "right"; dctx.fillText("mission time [s]", r, bot + 11);
    dctx.strokeStyle = "#c00"; dctx.lineWidth = 1.2; dctx.beginPath();
    let n = 0;
    for (let i = 0; i < zs.length; i++) {
      if (zs[i] === null) continue;
      const x = tx(tr.t[i]), y = zy(zs[i]);
      if (n) dctx.lineTo(x, y); else dctx.moveTo(x, y);
      n++;
    }
    dctx.stroke();
    const t = F.t[k], z = F.vehicle[k][2];
    dctx.strokeStyle = "#000"; dctx.setLineDash([3, 3]);
    dctx.beginPath(); dctx.moveTo(tx(t), top); dctx.lineTo(tx(t), bot); dctx.stroke();
    dctx.setLineDash([]);
    dctx.fillStyle = "#c00"; dctx.beginPath(); dctx.arc(tx(t), zy(z), 4, 0, 2 * Math.PI); dctx.fill();
    return n;
  }

  let current = 0;
  const state = { frame: 0, t: 0, vehicle: [0, 0], activeGlobal: -1, activeLocal: -1,
                  discardedGlobal: 0, discardedLocal: 0, drawCount: 0 };

  function draw(k) {
    current = k;
    const t = F.t[k];
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#fafafa";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.save();
    ctx.beginPath();
    ctx.rect(px(xmin), py(ymax), (xmax - xmin) * scale, (ymax - ymin) * scale);
    ctx.clip();
    ctx.fillStyle = "#dbe9f4";
    ctx.fillRect(px(xmin), py(ymax), (xmax - xmin) * scale, (ymax - ymin) * scale);
    if (land && land.complete && land.naturalWidth) {
      ctx.imageSmoothingEnabled = false;  // crisp coast cells
      const [lx0, ly0, lx1, ly1] = D.land.bounds;
      ctx.drawImage(land, px(lx0), py(ly1), (lx1 - lx0) * scale, (ly1 - ly0) * scale);
    }

    // current field arrows
    if (D.current) {
      const c = D.current, u = F.current_u[k], v = F.current_v[k];
      const len = c.cell * 0.45 / Math.max(c.max_speed, 1e-9);
      ctx.save();
      ctx.strokeStyle = "#4a7bb7";
      ctx.lineWidth = 1;
      for (let j = 0; j < c.y.length; j++) {
        for (let i = 0; i < c.x.length; i++) {
          const uu = u[j * c.x.length + i], vv = v[j * c.x.length + i];
          if (uu === null || vv === null) continue;
          const x0 = px(c.x[i]), y0 = py(c.y[j]);
          const x1 = px(c.x[i] + uu * len), y1 = py(c.y[j] + vv * len);
          ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1);
          const a = Math.atan2(y1 - y0, x1 - x0), h = 3;
          ctx.lineTo(x1 - h * Math.cos(a - 0.5), y1 - h * Math.sin(a - 0.5));
          ctx.moveTo(x1, y1);
          ctx.lineTo(x1 - h * Math.cos(a + 0.5), y1 - h * Math.sin(a + 0.5));
          ctx.stroke();
        }
      }
      ctx.restore();
    }

    // obstacles: true disc + uncertainty circle
    const ob = F.obstacles[k];
    for (let i = 0; i < ob.length; i++) circle(ob[i][0], ob[i][1], ob[i][2], "#555", null, 0.6);
    const ub = F.obstacle_bounds[k];
    for (let i = 0; i < ub.length; i++) circle(ub[i][0], ub[i][1], ub[i][2], "#000", "#000", 0.15);

    // global routes (Fig. 9: black dashed = current, orange dashed = discarded)
    const pos = F.stations[k];
    let activeG = -1, discG = 0;
    D.global_plans.forEach((g, gi) => {
      if (t < g.t) return;
      const pts = routePoints(g, pos);
      const tEnd = g.t_end === null ? Infinity : g.t_end;
      if (t < tEnd) { activeG = gi; polyline(pts, "#000", 1.5, [8, 6], 1.0); }
      else { discG++; polyline(pts, "#f80", 1.5, [8, 6], 0.45); }
    });

    // local paths (black = plan, green = refined, faded grey = discarded)
    let activeL = -1, discL = 0;
    D.local_plans.forEach((p, li) => {
      if (t < p.t0) return;
      const colour = p.kind === "refine" ? "#0a0" : "#000";
      if (t < p.t_end) { activeL = li; polyline(p.xy, colour, 3, [], 0.9); }
      else if (p.discarded) { discL++; polyline(p.xy, "#999", 2, [], 0.35); }
      else polyline(p.xy, colour, 1.5, [], 0.5);
    });

    // executed trajectory so far
    polyline(trailUntil(t), "#c00", 2, [], 0.9);
    // the 6-DOF vehicle's flown track so far (closed loop), dashed blue
    if (D.flown) polyline(flownUntil(t), "#06c", 1.5, [5, 3], 0.9);

    // stations
    const st = D.stations;
    for (let i = 0; i < pos.length; i++) {
      if (st.drifting[i] && st.drift_radius[i] > 0)
        circle(st.anchors[i][0], st.anchors[i][1], st.drift_radius[i], null, "#a0a", 0.8, 1);
    }
    for (let i = 0; i < pos.length; i++) {
      const s = stationStatus(i, k);
      const fill = !s.alive ? "#777" : s.visited ? "#2a2" : "#fd0";
      ctx.save();
      ctx.beginPath();
      ctx.arc(px(pos[i][0]), py(pos[i][1]), 5, 0, 2 * Math.PI);
      ctx.fillStyle = fill; ctx.fill();
      ctx.strokeStyle = s.drifting ? "#a0a" : "#000"; ctx.lineWidth = 1.5; ctx.stroke();
      ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
      labelInside(String(i + 1), px(pos[i][0]), py(pos[i][1]), 6, -6);
      ctx.restore();
    }

    // vehicle
    const veh = F.vehicle[k];
    ctx.save();
    ctx.fillStyle = "#c00";
    ctx.beginPath();
    ctx.arc(px(veh[0]), py(veh[1]), 6, 0, 2 * Math.PI);
    ctx.fill();
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.stroke();
    ctx.restore();
    startGoal(pos);
    ctx.restore();  // end of the map clip
    ctx.strokeStyle = "#666";
    ctx.strokeRect(px(xmin), py(ymax), (xmax - xmin) * scale, (ymax - ymin) * scale);
    const ticks = axes();
    state.scaleBar = scaleBar();
    state.speedKey = speedKey();
    state.ticks = ticks;
    state.depthPoints = drawDepth(k);

    clock.textContent = "t = " + fmtTime(t) + "   (remaining " + fmtTime(Math.max(D.budget - t, 0)) + ")";
    slider.value = String(k);
    state.frame = k; state.t = t; state.vehicle = veh.slice(0, 2);
    state.activeGlobal = activeG; state.activeLocal = activeL;
    state.discardedGlobal = discG; state.discardedLocal = discL; state.drawCount++;
    canvas.dataset.frame = String(k);
    canvas.dataset.t = t.toFixed(1);
    canvas.dataset.vehicle = veh[0].toFixed(1) + "," + veh[1].toFixed(1);
    canvas.dataset.activeGlobal = String(activeG);
    canvas.dataset.activeLocal = String(activeL);
    canvas.dataset.scaleBar = String(state.scaleBar);
    const g = activeG >= 0 ? D.global_plans[activeG] : null;
    nowTable.innerHTML = "";
    const rows = [
      ["time", fmtTime(t)],
      ["vehicle x, y, depth", veh.map((v) => v.toFixed(0)).join(", ") + " m"],
      ["global plan", g ? "#" + (activeG + 1) + " (" + g.reason + ")" : "-"],
      ["route", g ? routeLabel(g.route) : "-"],
      ["discarded plans", discG + " global, " + discL + " local"],
    ];
    for (const [a, b] of rows) {
      const tr = document.createElement("tr");
      const ta = document.createElement("td"); ta.textContent = a;
      const tb = document.createElement("td"); tb.textContent = b;
      tr.appendChild(ta); tr.appendChild(tb); nowTable.appendChild(tr);
    }
  }

  // -- interaction ----------------------------------------------------------------
  slider.addEventListener("input", () => draw(Number(slider.value)));
  let timer = null;
  function setPlaying(on) {
    if (on && !timer) {
      if (current >= nFrames - 1) draw(0);
      timer = setInterval(() => {
        if (current >= nFrames - 1) { setPlaying(false); return; }
        draw(current + 1);
      }, 1000 / D.fps);
      playBtn.innerHTML = "&#10074;&#10074; pause";
    } else if (!on && timer) {
      clearInterval(timer); timer = null;
      playBtn.innerHTML = "&#9654; play";
    }
  }
  playBtn.addEventListener("click", () => setPlaying(!timer));

  function stationAt(clientX, clientY) {
    const r = canvas.getBoundingClientRect();
    const mx = (clientX - r.left) * canvas.width / r.width, my = (clientY - r.top) * canvas.height / r.height;
    const pos = F.stations[current];
    let best = -1, bd = 10;
    for (let i = 0; i < pos.length; i++) {
      const d = Math.hypot(px(pos[i][0]) - mx, py(pos[i][1]) - my);
      if (d <= bd) { bd = d; best = i; }
    }
    return best;
  }
  canvas.addEventListener("mousemove", (ev) => {
    const i = stationAt(ev.clientX, ev.clientY);
    if (i < 0) { tip.style.display = "none"; tip.dataset.station = ""; return; }
    const s = stationStatus(i, current);
    const st = D.stations;
    const lines = [
      "station " + (i + 1) + (i === st.start ? " (start)" : i === st.goal ? " (goal)" : ""),
      "value " + st.values[i],
      (s.visited ? "visited" : "not visited") + ", " + (s.alive ? "alive" : "dead") + ", " +
        (s.drifting ? "drifting" : "fixed"),
    ];
    tip.textContent = lines.join("\n");
    tip.dataset.station = String(i + 1);
    tip.style.left = ev.clientX + 14 + "px";
    tip.style.top = ev.clientY + 14 + "px";
    tip.style.display = "block";
  });
  canvas.addEventListener("mouseleave", () => { tip.style.display = "none"; });

  // for scripted checks (tests) and the browser console
  window.uuvplanViewer = {
    state: state,
    setFrame: (k) => draw(Math.max(0, Math.min(nFrames - 1, k))),
    stationCanvasXY: (i) => [px(F.stations[current][i][0]), py(F.stations[current][i][1])],
    nFrames: nFrames,
  };
  layout();
  window.addEventListener("resize", () => { layout(); draw(current); });
  draw(0);
  document.body.dataset.ready = "1";
})();
