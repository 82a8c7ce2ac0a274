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

  // -- world to canvas ---------------------------------------------------------
  const [xmin, ymin, xmax, ymax] = D.bounds;
  const pad = 10;
  const scale = Math.min((canvas.width - 2 * pad) / (xmax - xmin), (canvas.height - 2 * pad) / (ymax - ymin));
  const px = (x) => pad + (x - xmin) * scale;
  const py = (y) => canvas.height - pad - (y - ymin) * scale;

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

  let current = 0;
  const state = { frame: 0, t: 0, vehicle: [0, 0], activeGlobal: -1, activeLocal: -1,
                  discardedGlobal: 0, discardedLocal: 0, drawCount: 0 };

  function draw(k) {
    current = k;
    const t = F.t[k];
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#dbe9f4";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (land && land.complete && land.naturalWidth) {
      ctx.imageSmoothingEnabled = false;  // crisp coast cells
      const [lx0, ly0, lx1, ly1] = D.land.bounds;
      ctx.drawImage(land, px(lx0), py(ly1), (lx1 - lx0) * scale, (ly1 - ly0) * scale);
    }
    ctx.strokeStyle = "#666";
    ctx.strokeRect(px(xmin), py(ymax), (xmax - xmin) * scale, (ymax - ymin) * scale);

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
      ctx.fillText(String(i + 1), px(pos[i][0]) + 6, py(pos[i][1]) - 6);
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
  draw(0);
  document.body.dataset.ready = "1";
})();
