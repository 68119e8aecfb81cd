// ROV DP operator console: one WebSocket (JSON messages, docs/console.md), a plan view on a
// canvas, uPlot charts, thruster bars, health and alarms. No other dependency, no network.
'use strict';
(function () {
  const $ = (id) => document.getElementById(id);
  const params = new URLSearchParams(location.search);
  const token = params.get('token');
  const WINDOW_S = 120; // plot window (sim s)
  const MAX_LAT = 5000; // latency samples kept

  const app = {
    ws: null, hello: null, state: null, connected: false, nextId: 1, replies: [],
    track: [], lastTrackT: -1,
    view: { n: 0, e: 0, half: 5 }, // plan view centre (m) and half-width (m)
    lat: { recv: [], paint: [], n: 0 },
    plotT: [], plotNE: [], plotD: [], plotYaw: [], lastPlot: 0, lastSimT: null,
  };
  window.rovConsole = app;
  const nowMs = () => performance.timeOrigin + performance.now();

  // ------------------------------------------------------------------ WebSocket
  function connect() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const url = `${proto}//${location.host}/ws${token ? '?token=' + encodeURIComponent(token) : ''}`;
    const ws = new WebSocket(url);
    app.ws = ws;
    ws.onopen = () => { app.connected = true; badge('conn', 'connected', 'ok'); };
    ws.onclose = () => {
      app.connected = false; badge('conn', 'disconnected', 'bad');
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      const t = nowMs();
      const m = JSON.parse(ev.data);
      if (m.type === 'state') {
        push(app.lat.recv, t - m.t_wall * 1000.0);
        app.lat.n += 1;
        m._recv = t;
        onState(m);
      } else if (m.type === 'hello') {
        app.hello = m;
        app.view.half = Math.min(5, m.cage.radius_m * 1.1);
      } else if (m.type === 'reply') {
        app.replies.push(m);
        const r = $('reply');
        r.textContent = `${m.cmd || ''}: ${m.message}`;
        r.className = m.ok ? 'ok' : 'bad';
      }
    };
  }
  function push(arr, v) { arr.push(v); if (arr.length > MAX_LAT) arr.shift(); }
  function send(obj) {
    if (!app.ws || app.ws.readyState !== 1) { $('reply').textContent = 'not connected'; return null; }
    obj.id = app.nextId++;
    app.ws.send(JSON.stringify(obj));
    return obj.id;
  }
  app.send = send;

  // ------------------------------------------------------------------ state
  let rafPending = false;
  function onState(s) {
    app.state = s;
    if (s.est && s.sim_t !== null) {
      if (app.lastSimT !== null && s.sim_t < app.lastSimT - 1.0) { // sim restarted
        app.track = []; app.plotT = []; app.plotNE = []; app.plotD = []; app.plotYaw = [];
      }
      app.lastSimT = s.sim_t;
      if (s.sim_t - app.lastTrackT >= 0.2) {
        app.lastTrackT = s.sim_t;
        app.track.push([s.est.n, s.est.e]);
        if (app.track.length > 3000) app.track.shift();
      }
      if (s.error && s.mode === 'dp') {
        app.plotT.push(s.sim_t); app.plotNE.push(s.error.ne);
        app.plotD.push(s.error.d); app.plotYaw.push(s.error.yaw_deg);
        while (app.plotT.length && app.plotT[0] < s.sim_t - WINDOW_S) {
          app.plotT.shift(); app.plotNE.shift(); app.plotD.shift(); app.plotYaw.shift();
        }
      }
    }
    if (!rafPending) { rafPending = true; requestAnimationFrame(render); }
  }

  function render() {
    rafPending = false;
    const s = app.state;
    if (!s) return;
    push(app.lat.paint, nowMs() - s.t_wall * 1000.0);
    badge('mode', `mode ${s.mode}`, s.mode === 'dp' ? 'ok' : (s.mode === 'stale' ? 'bad' : ''));
    $('simt').textContent = s.sim_t !== null ? `t = ${s.sim_t.toFixed(1)} s` : 't = ?';
    $('btn-dp-on').disabled = s.dp_enabled === true;
    $('btn-dp-off').disabled = s.dp_enabled === false;
    $('btn-thr-on').disabled = s.thrusters_enabled === true;
    $('btn-thr-off').disabled = s.thrusters_enabled === false;
    fillForm(s);
    drawPlan(s);
    drawBars(s.thrusters);
    drawHealth(s);
    const now = performance.now();
    if (now - app.lastPlot > 200) { app.lastPlot = now; updatePlots(); }
    const st = stats();
    $('lat').textContent = st.n ? `p50 ${st.recv_p50.toFixed(1)} ms, p95 ${st.recv_p95.toFixed(1)} ms (${st.n} msgs)` : '-';
  }

  function badge(id, text, cls) { const b = $(id); b.textContent = text; b.className = 'badge ' + (cls || ''); }

  let formTouched = false;
  // the operator is editing: stop filling the form from the state (focus or typing)
  ['sp-n', 'sp-e', 'sp-d', 'sp-yaw'].forEach((id) => ['focus', 'input'].forEach((ev) => $(id).addEventListener(ev, () => { formTouched = true; })));
  function fillForm(s) {
    if (formTouched || !s.setpoint) return;
    $('sp-n').value = s.setpoint.n.toFixed(2); $('sp-e').value = s.setpoint.e.toFixed(2);
    $('sp-d').value = s.setpoint.d.toFixed(2); $('sp-yaw').value = s.setpoint.yaw_deg.toFixed(1);
  }

  // ------------------------------------------------------------------ plan view
  const cv = $('plan');
  const ctx = cv.getContext('2d');
  function scale() { return (cv.width / 2) / app.view.half; } // px per m
  function toPx(n, e) { const k = scale(); return [cv.width / 2 + (e - app.view.e) * k, cv.height / 2 - (n - app.view.n) * k]; }
  function toNe(x, y) { const k = scale(); return [app.view.n - (y - cv.height / 2) / k, app.view.e + (x - cv.width / 2) / k]; }
  // for tests: the client offset (from the canvas centre, CSS px) of a point N, E
  app.nedToOffset = (n, e) => { const [x, y] = toPx(n, e); const r = cv.getBoundingClientRect();
    return { dx: (x - cv.width / 2) * r.width / cv.width, dy: (y - cv.height / 2) * r.height / cv.height }; };

  function follow(s) { // recentre only when the vehicle leaves the inner 60 % of the view
    if (!s.est) return;
    const h = app.view.half * 0.6;
    if (Math.abs(s.est.n - app.view.n) > h || Math.abs(s.est.e - app.view.e) > h) {
      app.view.n = Math.round(s.est.n); app.view.e = Math.round(s.est.e);
    }
  }

  function drawPlan(s) {
    follow(s);
    const W = cv.width, H = cv.height, k = scale();
    ctx.clearRect(0, 0, W, H);
    // grid, 1 / 5 / 10 m depending on the zoom
    const step = app.view.half > 30 ? 10 : (app.view.half > 10 ? 5 : 1);
    ctx.strokeStyle = '#173a52'; ctx.lineWidth = 1; ctx.fillStyle = '#4c6b82'; ctx.font = '10px sans-serif';
    const [n0, e0] = toNe(0, H), [n1, e1] = toNe(W, 0);
    for (let e = Math.ceil(e0 / step) * step; e <= e1; e += step) { const [x] = toPx(0, e); line(x, 0, x, H); ctx.fillText(`${e}`, x + 2, H - 3); }
    for (let n = Math.ceil(n0 / step) * step; n <= n1; n += step) { const [, y] = toPx(n, 0); line(0, y, W, y); ctx.fillText(`${n}`, 2, y - 2); }
    $('scale').textContent = `grid ${step} m`;
    const cage = app.hello ? app.hello.cage : null;
    if (cage) { // net cage wall
      const [cx, cy] = toPx(cage.center_n, cage.center_e);
      ctx.strokeStyle = '#5fa8d3'; ctx.lineWidth = 3; ctx.setLineDash([8, 4]);
      ctx.beginPath(); ctx.arc(cx, cy, cage.radius_m * k, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
    }
    // track
    if (app.track.length > 1) {
      ctx.strokeStyle = '#c9a23a'; ctx.lineWidth = 1.5; ctx.beginPath();
      app.track.forEach(([n, e], i) => { const [x, y] = toPx(n, e); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      ctx.stroke();
    }
    // USBL fixes (older = fainter)
    const fixes = s.usbl || [];
    fixes.forEach((f, i) => { const [x, y] = toPx(f.n, f.e); ctx.fillStyle = `rgba(111,195,255,${0.25 + 0.75 * (i + 1) / fixes.length})`;
      ctx.beginPath(); ctx.arc(x, y, 3, 0, 2 * Math.PI); ctx.fill(); });
    // setpoint and reference
    if (s.reference) { const [x, y] = toPx(s.reference.n, s.reference.e); ctx.fillStyle = '#ff6b6b88'; ctx.beginPath(); ctx.arc(x, y, 3, 0, 2 * Math.PI); ctx.fill(); }
    if (s.setpoint) {
      const [x, y] = toPx(s.setpoint.n, s.setpoint.e);
      ctx.strokeStyle = '#ff6b6b'; ctx.lineWidth = 2; line(x - 9, y, x + 9, y); line(x, y - 9, x, y + 9);
      heading(x, y, s.setpoint.yaw_deg, 22, '#ff6b6b');
    }
    if (s.truth) vehicle(s.truth, '#9fe6a0', false, k);
    if (s.est) {
      vehicle(s.est, '#ffd24a', true, k);
      const el = s.est.ellipse; const [x, y] = toPx(s.est.n, s.est.e);
      if (el && el.a !== null && el.b !== null) { // on top of the vehicle: it is often smaller
        ctx.strokeStyle = '#ff3df2'; ctx.lineWidth = 2; ctx.beginPath();
        // angle clockwise from N on a N-up canvas = canvas rotation (angle - 90 deg) from +x
        ctx.ellipse(x, y, Math.max(el.a * k, 1), Math.max(el.b * k, 1), (el.angle_deg - 90) * Math.PI / 180, 0, 2 * Math.PI);
        ctx.stroke();
      }
    }
    if (cage) inset(s, cage);
  }
  function line(x0, y0, x1, y1) { ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke(); }
  function heading(x, y, yawDeg, len, color) {
    const a = yawDeg * Math.PI / 180; ctx.strokeStyle = color; ctx.lineWidth = 2;
    line(x, y, x + Math.sin(a) * len, y - Math.cos(a) * len);
  }
  function vehicle(p, color, filled, k) { // a triangle of the vehicle's size (0.9 x 0.6 m), at least 14 px
    const [x, y] = toPx(p.n, p.e); const a = p.yaw_deg * Math.PI / 180;
    const L = Math.max(0.9 * k, 14) / 2, B = Math.max(0.6 * k, 9) / 2;
    const pt = (f, r) => [x + f * Math.sin(a) + r * Math.cos(a), y - f * Math.cos(a) + r * Math.sin(a)];
    const pts = [pt(L, 0), pt(-L, B), pt(-L * 0.6, 0), pt(-L, -B)];
    ctx.beginPath(); pts.forEach(([px, py], i) => (i ? ctx.lineTo(px, py) : ctx.moveTo(px, py))); ctx.closePath();
    if (filled) { ctx.fillStyle = color; ctx.fill(); } else { ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.stroke(); }
  }
  function inset(s, cage) { // the whole cage, top right
    const R = 55, cx = cv.width - R - 8, cy = R + 8, k = R / (cage.radius_m * 1.05);
    ctx.fillStyle = '#0b2233dd'; ctx.fillRect(cx - R - 4, cy - R - 4, 2 * R + 8, 2 * R + 8);
    ctx.strokeStyle = '#5fa8d3'; ctx.lineWidth = 1.5; ctx.beginPath(); ctx.arc(cx, cy, cage.radius_m * k, 0, 2 * Math.PI); ctx.stroke();
    const q = (n, e) => [cx + (e - cage.center_e) * k, cy - (n - cage.center_n) * k];
    ctx.strokeStyle = '#ffffff55'; const h = app.view.half * k, [vx, vy] = q(app.view.n, app.view.e); ctx.strokeRect(vx - h, vy - h, 2 * h, 2 * h);
    if (s.setpoint) { const [x, y] = q(s.setpoint.n, s.setpoint.e); ctx.fillStyle = '#ff6b6b'; ctx.fillRect(x - 2, y - 2, 4, 4); }
    if (s.est) { const [x, y] = q(s.est.n, s.est.e); ctx.fillStyle = '#ffd24a'; ctx.beginPath(); ctx.arc(x, y, 3, 0, 2 * Math.PI); ctx.fill(); }
    ctx.fillStyle = '#8b98a8'; ctx.font = '10px sans-serif'; ctx.fillText(`cage r ${cage.radius_m} m, ${cage.depth_m} m deep`, cx - R, cy + R + 14);
  }

  cv.addEventListener('click', (ev) => {
    const r = cv.getBoundingClientRect();
    const x = (ev.clientX - r.left) * cv.width / r.width, y = (ev.clientY - r.top) * cv.height / r.height;
    const [n, e] = toNe(x, y);
    const s = app.state || {};
    const ref = s.setpoint || s.est;
    if (!ref) { $('reply').textContent = 'no setpoint or estimate yet'; return; }
    const sp = { cmd: 'setpoint', n: round2(n), e: round2(e), d: round2(ref.d), yaw_deg: round2(ref.yaw_deg) };
    formTouched = false;
    send(sp);
  });
  function round2(x) { return Math.round(x * 100) / 100; }
  cv.addEventListener('wheel', (ev) => { ev.preventDefault(); zoom(ev.deltaY > 0 ? 1.25 : 0.8); }, { passive: false });
  function zoom(f) { app.view.half = Math.min(Math.max(app.view.half * f, 1), 200); if (app.state) drawPlan(app.state); }
  $('btn-zoom-in').onclick = () => zoom(0.8);
  $('btn-zoom-out').onclick = () => zoom(1.25);
  $('btn-zoom-cage').onclick = () => { if (app.hello) { const c = app.hello.cage; app.view = { n: c.center_n, e: c.center_e, half: c.radius_m * 1.1 }; } if (app.state) drawPlan(app.state); };

  // ------------------------------------------------------------------ commands
  $('btn-dp-on').onclick = () => send({ cmd: 'dp', on: true });
  $('btn-dp-off').onclick = () => send({ cmd: 'dp', on: false });
  $('btn-hold').onclick = () => send({ cmd: 'hold' });
  $('btn-thr-on').onclick = () => send({ cmd: 'thrusters', on: true });
  $('btn-thr-off').onclick = () => send({ cmd: 'thrusters', on: false });
  $('spform').addEventListener('submit', (ev) => {
    ev.preventDefault();
    const v = (id) => parseFloat($(id).value);
    formTouched = false;
    send({ cmd: 'setpoint', n: v('sp-n'), e: v('sp-e'), d: v('sp-d'), yaw_deg: v('sp-yaw') });
  });

  // ------------------------------------------------------------------ plots, bars, health
  const plotOpts = (title, series, scales, axes) => ({
    width: 560, height: 150, legend: { show: true }, cursor: { show: false },
    scales: Object.assign({ x: { time: false } }, scales), series: [{ label: 't (s)' }].concat(series),
    axes: [{ stroke: '#8b98a8', grid: { stroke: '#223040' } }].concat(axes),
  });
  const ax = (scale, side, label) => ({ scale, side, label, stroke: '#8b98a8', grid: { stroke: '#223040', show: side === 3 } });
  const plotNE = new uPlot(plotOpts('ne', [{ label: 'N-E error (m)', stroke: '#ffd24a', scale: 'm' }], { m: { auto: true } }, [ax('m', 3, 'm')]), [[], []], $('plot-ne'));
  const plotDY = new uPlot(plotOpts('dy', [
    { label: 'depth error (m)', stroke: '#6fc3ff', scale: 'm' },
    { label: 'heading error (deg)', stroke: '#ff9f4a', scale: 'deg' }],
  { m: { auto: true }, deg: { auto: true } }, [ax('m', 3, 'm'), ax('deg', 1, 'deg')]), [[], [], []], $('plot-dy'));
  function fitPlots() {
    const w = Math.max($('right').clientWidth - 24, 300);
    plotNE.setSize({ width: w, height: 150 }); plotDY.setSize({ width: w, height: 150 });
  }
  window.addEventListener('resize', fitPlots); fitPlots();
  function updatePlots() {
    plotNE.setData([app.plotT.slice(), app.plotNE.slice()]);
    plotDY.setData([app.plotT.slice(), app.plotD.slice(), app.plotYaw.slice()]);
  }

  const bars = [];
  for (let i = 0; i < 6; i++) {
    const d = document.createElement('div'); d.className = 'bar';
    d.innerHTML = '<div class="track"><div class="zero"></div><div class="fill"></div></div><div class="lbl">T' + (i + 1) + '</div><div class="val dim">-</div>';
    $('bars').appendChild(d); bars.push(d);
  }
  function drawBars(u) {
    bars.forEach((d, i) => {
      const f = d.querySelector('.fill'), v = u ? u[i] : 0;
      const h = Math.min(Math.abs(v), 1) * 50;
      f.style.top = (v >= 0 ? 50 - h : 50) + '%'; f.style.height = h + '%';
      f.className = 'fill' + (v < 0 ? ' neg' : '') + (Math.abs(v) >= 0.98 ? ' sat' : '');
      d.querySelector('.val').textContent = u ? v.toFixed(2) : '-';
    });
  }
  function drawHealth(s) {
    const e = s.ekf;
    if (e) {
      const lvl = ['ok', 'warn', 'error', 'stale'][e.level] || e.level;
      const sig = (x, u) => (x === null || x === undefined ? '?' : x.toFixed(u === 'deg' ? 2 : 3) + ' ' + u);
      $('ekf').innerHTML = `<b class="${lvl === 'ok' ? 'ok' : 'bad'}">${lvl}</b> ${escapeHtml(e.message)}<br>` +
        `&sigma;<sub>h</sub> ${sig(e.sigma_h_m, 'm')}, &sigma;<sub>d</sub> ${sig(e.sigma_d_m, 'm')}, &sigma;<sub>&psi;</sub> ${sig(e.sigma_psi_deg, 'deg')}`;
      $('ekf').className = '';
      const rows = Object.entries(e.sensors).map(([k, h]) => {
        const state = h.stuck ? ['stuck', 'bad'] : (h.stale ? ['stale', 'bad'] : ['ok', 'ok']);
        return `<tr><td>${k}</td><td>${h.age_s === null ? '-' : h.age_s.toFixed(2)}</td><td>${h.rate_hz === null ? '-' : h.rate_hz.toFixed(1)}</td>` +
          `<td>${h.gated}</td><td class="${state[1]}">${state[0]}</td></tr>`;
      });
      document.querySelector('#sensors tbody').innerHTML = rows.join('');
    }
    const al = s.alarms || [];
    $('alarms').innerHTML = al.length ? al.map((a) => `<li class="${a.level}" data-id="${a.id}">${escapeHtml(a.text)}</li>`).join('') : '<li class="dim">none</li>';
  }
  function escapeHtml(t) { return String(t).replace(/[&<>"]/g, (ch) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[ch])); }

  // ------------------------------------------------------------------ latency statistics
  function pct(arr, p) {
    if (!arr.length) return NaN;
    const a = arr.slice().sort((x, y) => x - y);
    return a[Math.min(a.length - 1, Math.floor(p / 100 * a.length))];
  }
  function stats() {
    return { n: app.lat.recv.length, total: app.lat.n,
      recv_p50: pct(app.lat.recv, 50), recv_p95: pct(app.lat.recv, 95), recv_max: app.lat.recv.length ? Math.max(...app.lat.recv) : NaN,
      paint_p50: pct(app.lat.paint, 50), paint_p95: pct(app.lat.paint, 95) };
  }
  app.stats = stats;
  app.resetStats = () => { app.lat.recv = []; app.lat.paint = []; };

  connect();
})();
