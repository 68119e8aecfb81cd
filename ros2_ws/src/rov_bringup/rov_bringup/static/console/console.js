// ROV DP operator console: one WebSocket (JSON messages, docs/console.md), a plan view on a
// canvas, a depth view, the numeric readout, uPlot charts, thruster bars, health, alarms and the
// event log (with the server's history from before the page was opened). No other dependency.
'use strict';
(function () {
  const $ = (id) => document.getElementById(id);
  const params = new URLSearchParams(location.search);
  const token = params.get('token');
  const WINDOW_S = 120; // plot and depth view window (sim s)
  const KEEP_S = 600; // samples kept for the track (sim s)
  const SAMPLE_DT = 0.2; // one sample per 0.2 sim-s, as the server's history (HISTORY_DT_S)
  const MAX_LAT = 5000; // latency samples kept (for stats(): the test and the bench)
  const MAX_EVENTS = 200; // events shown (the server keeps as many: EVENTS_KEEP)
  // The latency shown on the page. A p95 over the first handful of messages is meaningless (with
  // 20 samples the nearest-rank p95 is the largest one) and the first messages after a (re)connect
  // time the page's own start-up (parsing, first layout, the socket's first burst), not the suite:
  // an operator saw "p95 7819.9 ms" in the first second. So samples of the first LAT_WARMUP_MS
  // after the socket opened are not recorded, the figures shown are over the last LAT_WINDOW_MS
  // only (a stall a minute ago does not stay on screen), and p95 is shown from LAT_MIN_P95
  // samples in that window on (4 s at 25 Hz), p50 from LAT_MIN_P50.
  const LAT_WARMUP_MS = 2000, LAT_WINDOW_MS = 30000, LAT_MIN_P95 = 100, LAT_MIN_P50 = 10;

  const app = {
    ws: null, hello: null, state: null, connected: false, nextId: 1, replies: [],
    // samples: [t, n, e, d, yaw_deg, sp_d, err_ne, err_d, err_yaw_deg, dp] (HISTORY_FIELDS)
    samples: [], historyRows: 0,
    events: new Map(), eventsDirty: false, // seq -> event
    view: { n: 0, e: 0, half: 5 }, // plan view centre (m) and half-width (m)
    lat: { recv: [], paint: [], n: 0, win: [], openedAt: null },
    lastPlot: 0,
  };
  window.rovConsole = app;
  const nowMs = () => performance.timeOrigin + performance.now();

  // ------------------------------------------------------------------ WebSocket
  function connect() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const url = `${proto}//${location.host}/ws${token ? '?token=' + encodeURIComponent(token) : ''}`;
    const ws = new WebSocket(url);
    app.ws = ws;
    ws.onopen = () => {
      app.connected = true; badge('conn', 'connected', 'ok');
      app.lat.openedAt = nowMs(); app.lat.win = [];
    };
    ws.onclose = () => {
      app.connected = false; badge('conn', 'disconnected', 'bad');
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      const t = nowMs();
      const m = JSON.parse(ev.data);
      if (m.type === 'state') {
        if (app.lat.openedAt !== null && t - app.lat.openedAt >= LAT_WARMUP_MS) {
          const l = t - m.t_wall * 1000.0;
          push(app.lat.recv, l); app.lat.win.push([t, l]);
          app.lat.n += 1;
        }
        m._recv = t;
        onState(m);
      } else if (m.type === 'history') {
        onHistory(m);
      } else if (m.type === 'event') {
        addEvent(m);
      } else if (m.type === 'hello') {
        app.hello = m;
        app.view.half = Math.min(5, m.cage.radius_m * 1.1);
        if (m.coverage) onCoverage(m.coverage);
      } else if (m.type === 'coverage') {
        onCoverage(m);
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

  // ------------------------------------------------------------------ state and history
  let rafPending = false;
  function sampleOf(s) { // a state message -> a history row (as console_history.ConsoleMemory.sample)
    const dp = s.mode === 'dp', er = s.error || {};
    const num = (x) => (x === undefined || x === null ? null : x);
    return [s.sim_t, s.est.n, s.est.e, s.est.d, s.est.yaw_deg, s.setpoint ? s.setpoint.d : null,
      dp ? num(er.ne) : null, dp ? num(er.d) : null, dp ? num(er.yaw_deg) : null, dp ? 1 : 0];
  }
  function addSample(row) {
    const a = app.samples, last = a.length ? a[a.length - 1][0] : null;
    if (last !== null && row[0] < last - 1.0) a.length = 0; // sim restarted
    else if (last !== null && row[0] - last < SAMPLE_DT * 0.999) return;
    a.push(row);
    while (a.length && a[0][0] < row[0] - KEEP_S) a.shift();
  }
  function onHistory(h) { // the server's memory: rows before this page was opened, and events
    const rows = h.rows || [];
    const live = app.samples.filter((r) => !rows.length || r[0] > rows[rows.length - 1][0]);
    app.samples = [];
    rows.forEach(addSample); live.forEach(addSample);
    app.historyRows = rows.length;
    (h.events || []).forEach(addEvent);
    if (app.state) scheduleRender();
  }
  function addEvent(ev) {
    if (app.events.has(ev.seq)) return;
    app.events.set(ev.seq, ev);
    if (app.events.size > MAX_EVENTS) app.events.delete(Math.min(...app.events.keys()));
    app.eventsDirty = true; scheduleRender();
  }
  function onState(s) {
    app.state = s;
    if (s.est && s.sim_t !== null) addSample(sampleOf(s));
    scheduleRender();
  }
  function scheduleRender() { if (!rafPending) { rafPending = true; requestAnimationFrame(render); } }

  function render() {
    rafPending = false;
    const s = app.state;
    if (!s) return;
    app.rendered = s; // what the page shows now (tests compare the readout with it)
    if (app.lat.openedAt !== null && nowMs() - app.lat.openedAt >= LAT_WARMUP_MS) push(app.lat.paint, nowMs() - s.t_wall * 1000.0);
    badge('mode', `mode ${s.mode}`, s.mode === 'dp' ? 'ok' : (s.mode === 'stale' ? 'bad' : ''));
    $('mode').classList.add('big');
    drawArmed(s.thrusters_enabled);
    $('simt').textContent = s.sim_t !== null ? `t = ${s.sim_t.toFixed(1)} s` : 't = ?';
    $('btn-dp-on').disabled = s.dp_enabled === true;
    $('btn-dp-off').disabled = s.dp_enabled === false;
    $('btn-thr-on').disabled = s.thrusters_enabled === true;
    $('btn-thr-off').disabled = s.thrusters_enabled === false;
    fillForm(s);
    drawFly(s);
    drawReadout(s.readout);
    drawPlan(s);
    drawBars(s.thrusters);
    drawHealth(s);
    drawNet(s);
    if (app.eventsDirty) drawEvents();
    const now = performance.now();
    if (now - app.lastPlot > 200) { app.lastPlot = now; updatePlots(); drawDepth(s); }
    $('lat').textContent = latencyText();
  }

  function drawArmed(on) { // thrusters/enabled: the allocator's gate
    const b = $('armed');
    const [text, cls, attr] = on === true ? ['ARMED', 'armed', 'true'] : (on === false ? ['DISARMED', 'disarmed', 'false'] : ['armed ?', '', 'unknown']);
    if (b.dataset.armed === attr) return;
    b.textContent = text; b.className = 'badge big ' + cls; b.dataset.armed = attr;
    b.title = on === true ? 'thrusters/enabled true: the thrusters follow the controller' : (on === false ? 'thrusters/enabled false: zero thrust' : 'no thrusters/enabled message yet');
  }

  function drawReadout(ro) { // console_state.readout: text with units, computed by the server
    if (!ro) return;
    const tb = document.querySelector('#readout tbody');
    if (tb.rows.length !== ro.rows.length) {
      tb.innerHTML = ro.rows.map((r) => `<tr id="ro-${r.id}"><td class="lbl">${escapeHtml(r.label)}</td><td class="est"></td>` +
        `<td class="sp"></td><td class="err"></td><td class="unit">${escapeHtml(r.unit)}</td></tr>`).join('');
    }
    ro.rows.forEach((r, i) => {
      const c = tb.rows[i].cells;
      if (c[1].textContent !== r.est) c[1].textContent = r.est;
      if (c[2].textContent !== r.sp) c[2].textContent = r.sp;
      if (c[3].textContent !== r.err) c[3].textContent = r.err;
    });
  }

  function drawEvents() {
    app.eventsDirty = false;
    const evs = [...app.events.values()].sort((a, b) => b.seq - a.seq); // newest first
    const two = (x) => String(x).padStart(2, '0');
    $('events').innerHTML = evs.map((e) => {
      const d = new Date(e.t_wall * 1000);
      const t = `${two(d.getHours())}:${two(d.getMinutes())}:${two(d.getSeconds())}`;
      const sim = e.sim_t === null || e.sim_t === undefined ? '' : ` t=${e.sim_t.toFixed(1)}`;
      return `<li class="${e.level}" data-seq="${e.seq}" data-kind="${escapeHtml(e.kind)}"><span class="t">${t}${sim}</span>` +
        `<span class="kind">${escapeHtml(e.kind)}</span>${escapeHtml(e.text)}</li>`;
    }).join('');
    $('events-n').textContent = `(${evs.length}, newest first)`;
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
    if (app.samples.length > 1) {
      ctx.strokeStyle = '#c9a23a'; ctx.lineWidth = 1.5; ctx.beginPath();
      app.samples.forEach((r, i) => { const [x, y] = toPx(r[1], r[2]); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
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
    drawPlanExtras(s, k);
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
    const R = Math.round(Math.min(55, cv.width * 0.085)), cx = cv.width - R - 8, cy = R + 8, k = R / (cage.radius_m * 1.05);
    ctx.fillStyle = '#0b2233dd'; ctx.fillRect(cx - R - 4, cy - R - 4, 2 * R + 8, 2 * R + 8);
    ctx.strokeStyle = '#5fa8d3'; ctx.lineWidth = 1.5; ctx.beginPath(); ctx.arc(cx, cy, cage.radius_m * k, 0, 2 * Math.PI); ctx.stroke();
    if (cage.inner_radius_m) { ctx.strokeStyle = '#ff8c33'; ctx.lineWidth = 1; ctx.beginPath(); ctx.arc(cx, cy, cage.inner_radius_m * k, 0, 2 * Math.PI); ctx.stroke(); }
    const q = (n, e) => [cx + (e - cage.center_e) * k, cy - (n - cage.center_n) * k];
    ctx.strokeStyle = '#ffffff55'; const h = app.view.half * k, [vx, vy] = q(app.view.n, app.view.e); ctx.strokeRect(vx - h, vy - h, 2 * h, 2 * h);
    if (s.setpoint) { const [x, y] = q(s.setpoint.n, s.setpoint.e); ctx.fillStyle = '#ff6b6b'; ctx.fillRect(x - 2, y - 2, 4, 4); }
    if (s.est) { const [x, y] = q(s.est.n, s.est.e); ctx.fillStyle = '#ffd24a'; ctx.beginPath(); ctx.arc(x, y, 3, 0, 2 * Math.PI); ctx.fill(); }
    ctx.fillStyle = '#8b98a8'; ctx.font = '10px sans-serif'; ctx.fillText(`cage r ${cage.radius_m} m (margin ${cage.margin_m}), ${cage.depth_m} m deep`, cx - R - 4, cy + R + 14, 2 * R + 8);
  }

  cv.addEventListener('click', (ev) => {
    const r = cv.getBoundingClientRect();
    const x = (ev.clientX - r.left) * cv.width / r.width, y = (ev.clientY - r.top) * cv.height / r.height;
    const [n, e] = toNe(x, y);
    const s = app.state || {};
    const ref = s.setpoint || s.est;
    if (!ref) { $('reply').textContent = 'no setpoint or estimate yet'; return; }
    if (app.tool === 'survey') return; // a drag
    if (app.tool !== 'setpoint') { planClick(n, e, ref); return; }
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


  // ------------------------------------------------------------------ flying (issue 26)
  // Every command is the standard interface a ros2 user has (docs/console.md): the mode and the
  // survey are the controller's parameters, goto / path go out on dp/goto / dp/path, the jog on
  // dp/cmd_vel, the gamepad on joy. The plan-view tool: 'setpoint' (a click = new setpoint),
  // 'goto' (a click = go there at the speed), 'path' (clicks = waypoints, then send), 'survey'
  // (drag a rectangle, then send).
  app.tool = 'setpoint'; app.draft = []; app.survey = null; // survey: {a: [n, e], b: [n, e]}
  const TOOL_HINT = { setpoint: 'click the plan view: setpoint', goto: 'click the plan view: go there',
    path: 'click waypoints, then send path', survey: 'drag a rectangle, then send survey' };
  const PILOT = ['manual', 'assisted'];
  function num(id, dflt) { const v = parseFloat($(id).value); return isFinite(v) ? v : dflt; }
  function setTool(t) {
    app.tool = app.tool === t ? 'setpoint' : t; // a second press: back to setpoints
    app.draft = []; app.survey = null;
    $('tool-hint').textContent = TOOL_HINT[app.tool];
    document.querySelectorAll('button.tool').forEach((b) => b.classList.toggle('armed-tool', b.dataset.tool === app.tool));
    drawDraft();
  }
  app.setTool = setTool;
  document.querySelectorAll('button.mode').forEach((b) => {
    b.onclick = () => {
      if (b.dataset.tool) { setTool(b.dataset.tool); return; }
      const m = b.dataset.mode, obj = { cmd: 'mode', mode: m };
      if (PILOT.includes(m)) { obj.depth_hold = $('hold-depth').checked; obj.heading_hold = $('hold-heading').checked; }
      send(obj);
    };
  });
  ['hold-depth', 'hold-heading'].forEach((id) => $(id).addEventListener('change', () => {
    const s = app.state; // in manual / assisted the holds apply at once
    if (s && PILOT.includes(s.mode)) send({ cmd: 'mode', mode: s.mode, depth_hold: $('hold-depth').checked, heading_hold: $('hold-heading').checked });
  }));
  let flyDepthTouched = false;
  $('fly-depth').addEventListener('input', () => { flyDepthTouched = true; });
  function depthOf(ref) { const d = parseFloat($('fly-depth').value); return isFinite(d) ? d : round2(ref.d); }
  function planClick(n, e, ref) { // a click with a tool: goto or a path waypoint
    if (app.tool === 'goto') {
      send({ cmd: 'goto', n: round2(n), e: round2(e), d: round2(ref.d), yaw_deg: round2(ref.yaw_deg), speed: num('fly-speed', 0.25) });
    } else if (app.tool === 'path') {
      app.draft.push([round2(n), round2(e), depthOf(ref)]); drawDraft();
    }
  }
  function surveyOf(a, b) { // the rectangle's lawnmower: lines along its longer side
    const dn = Math.abs(b[0] - a[0]), de = Math.abs(b[1] - a[1]);
    const nMin = Math.min(a[0], b[0]), nMax = Math.max(a[0], b[0]), eMin = Math.min(a[1], b[1]);
    const along = dn >= de; // lines north from the SW corner, stepping east; else east from NW, stepping south
    return { origin: along ? [round2(nMin), round2(eMin)] : [round2(nMax), round2(eMin)],
      length_m: round2(along ? dn : de), width_m: round2(along ? de : dn), line_heading_deg: along ? 0 : 90 };
  }
  function lawnmower(sv, spacing, depth) { // as rov_dp_controller.guidance.survey.lawnmower (preview)
    const chi = sv.line_heading_deg * Math.PI / 180, al = [Math.cos(chi), Math.sin(chi)], ri = [-Math.sin(chi), Math.cos(chi)];
    const n = Math.floor(sv.width_m / spacing + 1e-9) + 1, wp = [];
    for (let i = 0; i < n; i++) {
      const a = [sv.origin[0] + i * spacing * ri[0], sv.origin[1] + i * spacing * ri[1]];
      const b = [a[0] + sv.length_m * al[0], a[1] + sv.length_m * al[1]];
      (i % 2 ? [b, a] : [a, b]).forEach((p) => wp.push([p[0], p[1], depth]));
    }
    return wp;
  }
  app.surveyOf = surveyOf; app.lawnmower = lawnmower;
  function drawDraft() {
    const n = app.draft.length, sv = app.survey;
    $('btn-plan-send').textContent = app.tool === 'survey' ? 'send survey' : 'send path';
    $('btn-plan-send').disabled = !((app.tool === 'path' && n > 0) || (app.tool === 'survey' && sv));
    $('btn-plan-clear').disabled = !(n || sv);
    $('plan-draft').textContent = app.tool === 'path' ? `${n} waypoint(s)` :
      (app.tool === 'survey' && sv ? `${sv.length_m} x ${sv.width_m} m` : '');
    if (app.state) drawPlan(app.state);
  }
  $('btn-plan-clear').onclick = () => { app.draft = []; app.survey = null; drawDraft(); };
  $('btn-plan-send').onclick = () => {
    if (app.tool === 'path' && app.draft.length) {
      send({ cmd: 'path', waypoints: app.draft, speed: num('fly-speed', 0.25) });
      app.draft = [];
    } else if (app.tool === 'survey' && app.survey) {
      const sv = app.survey, ref = (app.state && (app.state.setpoint || app.state.est)) || { d: 0 };
      send(Object.assign({ cmd: 'survey', spacing_m: num('fly-spacing', 1), depth_m: depthOf(ref), speed: num('fly-speed', 0.25) }, sv));
      app.lastSurvey = sv; app.survey = null;
    }
    drawDraft();
  };
  let drag = null; // survey: mousedown .. mouseup on the plan view
  function eventNe(ev) {
    const r = cv.getBoundingClientRect();
    return toNe((ev.clientX - r.left) * cv.width / r.width, (ev.clientY - r.top) * cv.height / r.height);
  }
  cv.addEventListener('mousedown', (ev) => { if (app.tool === 'survey') { drag = eventNe(ev); } });
  cv.addEventListener('mousemove', (ev) => {
    if (!drag) return;
    const b = eventNe(ev);
    if (Math.hypot(b[0] - drag[0], b[1] - drag[1]) > 0.2) { app.survey = surveyOf(drag, b); drawDraft(); }
  });
  window.addEventListener('mouseup', () => { drag = null; });
  function drawPlanExtras(s, k) { // the cage margin, the active plan and the drafts
    const cage = app.hello ? app.hello.cage : null;
    if (cage && cage.inner_radius_m) {
      const [cx, cy] = toPx(cage.center_n, cage.center_e);
      ctx.strokeStyle = '#ff8c33'; ctx.lineWidth = 1.5; ctx.setLineDash([4, 4]);
      ctx.beginPath(); ctx.arc(cx, cy, cage.inner_radius_m * k, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
    }
    const poly = (wp, color, dash, from) => {
      if (!wp.length) return;
      ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineWidth = 2; ctx.setLineDash(dash); ctx.beginPath();
      const pts = from ? [from].concat(wp) : wp;
      pts.forEach((p, i) => { const [x, y] = toPx(p[0], p[1]); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      ctx.stroke(); ctx.setLineDash([]);
      wp.forEach((p) => { const [x, y] = toPx(p[0], p[1]); ctx.fillRect(x - 3, y - 3, 6, 6); });
    };
    if (s.plan) poly(s.plan.waypoints, '#4dffd9', [], null);
    if (s.progress && s.plan && s.plan.waypoints[s.progress.leg]) { // the active leg's end
      const p = s.plan.waypoints[s.progress.leg], [x, y] = toPx(p[0], p[1]);
      ctx.strokeStyle = '#4dffd9'; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(x, y, 7, 0, 2 * Math.PI); ctx.stroke();
    }
    const ref = s.setpoint || s.est;
    if (app.tool === 'path' && app.draft.length) poly(app.draft, '#4dffd988', [6, 4], ref ? [ref.n, ref.e] : null);
    if (app.tool === 'survey' && app.survey) poly(lawnmower(app.survey, Math.max(num('fly-spacing', 1), 0.05), 0), '#4dffd988', [6, 4], null);
  }
  const modeButtons = [...document.querySelectorAll('button.mode')];
  let flyShown = null;
  function setText(el, text) { if (el.textContent !== text) el.textContent = text; } // no needless layout
  function drawFly(s) { // the DOM is written only where it changes (this runs on every frame)
    const shown = s.mode === 'dp' ? 'station' : s.mode;
    if (shown !== flyShown) {
      flyShown = shown;
      modeButtons.forEach((b) => b.classList.toggle('active', (b.dataset.mode || b.dataset.tool) === shown));
    }
    const ip = $('inpos'), on = s.in_position === true ? 'true' : 'false';
    if (ip.dataset.on !== on) { ip.dataset.on = on; ip.textContent = on === 'true' ? 'IN POSITION' : 'in position'; }
    const p = s.progress;
    setText($('progress'), p ? `${s.mode}: leg ${p.leg + 1}/${p.legs}, along ${p.along_track_m.toFixed(2)} of ${p.leg_length_m.toFixed(2)} m, ` +
      `cross ${p.cross_track_m >= 0 ? '+' : ''}${p.cross_track_m.toFixed(2)} m, ${Math.ceil(p.time_to_go_s)} s to go` : 'no plan');
    const hd = $('hold-depth'), hh = $('hold-heading');
    if (s.holds && document.activeElement !== hd && document.activeElement !== hh) {
      if (hd.checked !== s.holds.depth) hd.checked = s.holds.depth;
      if (hh.checked !== s.holds.heading) hh.checked = s.holds.heading;
    }
    const d = $('fly-depth'), ref = s.setpoint || s.est; // the depth held, until the operator edits it
    if (!flyDepthTouched && document.activeElement !== d && ref && d.value !== ref.d.toFixed(1)) d.value = ref.d.toFixed(1);
  }

  // keyboard jog: the stick of manual / assisted on dp/cmd_vel, sent at JOG_HZ while a key is
  // held; released keys, a lost focus or a hidden page send zero at once (the deadman), and the
  // server stops a stream that goes silent (jog_deadman_s)
  const JOG_HZ = 10, JOG_KEYS = { w: [0, 1], s: [0, -1], d: [1, 1], a: [1, -1], f: [2, 1], r: [2, -1], e: [3, 1], q: [3, -1] };
  const YAW_DEG_PER_MPS = 50; // the yaw rate of the jog speed (0.2 m/s: 10 deg/s)
  app.jog = { keys: new Set(), timer: null, sent: [] };
  function jogVector() {
    const v = [0, 0, 0, 0], sp = Math.min(Math.max(num('jog-speed', 0.2), 0), 2);
    app.jog.keys.forEach((k) => { const [i, sg] = JOG_KEYS[k]; v[i] += sg; });
    return { cmd: 'jog', u: v[0] * sp, v: v[1] * sp, w: v[2] * sp, r_deg: v[3] * Math.min(sp * YAW_DEG_PER_MPS, 90) };
  }
  function jogSend() {
    const m = jogVector();
    if (app.ws && app.ws.readyState === 1) app.ws.send(JSON.stringify(m)); // no id: a stream, no reply
    app.jog.sent.push(m); if (app.jog.sent.length > 50) app.jog.sent.shift();
    const on = app.jog.keys.size > 0;
    $('jog').classList.toggle('on', on);
    $('jog').textContent = on ? `jog ${[...app.jog.keys].join('').toUpperCase()}` : 'jog WASD RF QE';
  }
  function jogStop() {
    const was = app.jog.keys.size > 0 || app.jog.timer !== null;
    app.jog.keys.clear();
    if (app.jog.timer !== null) { clearInterval(app.jog.timer); app.jog.timer = null; }
    if (was) jogSend();
  }
  app.jogStop = jogStop;
  const typing = () => { const a = document.activeElement; return a && (a.tagName === 'INPUT' || a.tagName === 'TEXTAREA'); };
  window.addEventListener('keydown', (ev) => {
    const k = ev.key.toLowerCase();
    if (!(k in JOG_KEYS) || typing() || ev.ctrlKey || ev.altKey || ev.metaKey) return;
    ev.preventDefault();
    if (app.jog.keys.has(k)) return; // autorepeat: the timer sends
    app.jog.keys.add(k); jogSend();
    if (app.jog.timer === null) app.jog.timer = setInterval(jogSend, 1000 / JOG_HZ);
  });
  window.addEventListener('keyup', (ev) => {
    const k = ev.key.toLowerCase();
    if (!app.jog.keys.has(k)) return;
    app.jog.keys.delete(k);
    if (app.jog.keys.size === 0) jogStop(); else jogSend();
  });
  window.addEventListener('blur', jogStop);
  document.addEventListener('visibilitychange', () => { if (document.hidden) { jogStop(); padRelease(); } });

  // gamepad (the browser Gamepad API, standard mapping): its axes and buttons go to the server
  // at PAD_HZ, which publishes them as the stock joy node would (sensor_msgs/Joy on joy, the
  // layout of config/joy.yaml: deadman = left shoulder, A assisted, B hold, X manual, Y station,
  // back off, d-pad up / left the holds); the controller maps them. Lost focus: all released.
  const PAD_HZ = 20;
  app.pad = { id: null, sent: 0, last: null };
  function padMessage(gp) { // -> the joy command of one Gamepad
    return { cmd: 'joy', mapping: gp.mapping, axes: [...gp.axes].slice(0, 8).map((x) => +x || 0),
      buttons: [...gp.buttons].slice(0, 20).map((b) => (typeof b === 'number' ? b : b.value || (b.pressed ? 1 : 0))) };
  }
  app.padMessage = padMessage;
  function padRelease() {
    if (app.pad.id === null || !app.ws || app.ws.readyState !== 1) return;
    app.ws.send(JSON.stringify({ cmd: 'joy', axes: [0, 0, 0, 0], buttons: [] }));
  }
  let padTimer = null; // polling runs only while a gamepad is connected (from 'gamepadconnected' on)
  function padPoll() {
    const pads = navigator.getGamepads ? [...navigator.getGamepads()].filter((g) => g && g.connected) : [];
    const gp = pads[0];
    if (!gp) {
      if (app.pad.id !== null) { padRelease(); app.pad.id = null; $('gamepad').textContent = 'gamepad: none'; }
      clearInterval(padTimer); padTimer = null;
      return;
    }
    if (gp.mapping !== 'standard') { $('gamepad').textContent = `gamepad ${gp.id}: not the standard mapping, not used`; return; }
    if (app.pad.id !== gp.id) { app.pad.id = gp.id; $('gamepad').textContent = `gamepad: ${gp.id.slice(0, 24)} (hold LB)`; }
    if (!document.hasFocus() || !app.ws || app.ws.readyState !== 1) return;
    const m = padMessage(gp);
    app.ws.send(JSON.stringify(m)); app.pad.sent += 1; app.pad.last = m;
  }
  window.addEventListener('gamepadconnected', () => { if (padTimer === null) padTimer = setInterval(padPoll, 1000 / PAD_HZ); });

  // ------------------------------------------------------------------ plots, bars, health
  const PLOT_H = 112;
  const plotOpts = (title, series, scales, axes) => ({
    width: 400, height: PLOT_H, legend: { show: true }, cursor: { show: false },
    scales: Object.assign({ x: { time: false } }, scales), series: [{ label: 't (s)' }].concat(series),
    axes: [{ stroke: '#8b98a8', grid: { stroke: '#223040' } }].concat(axes),
  });
  const ax = (scale, side, label) => ({ scale, side, label, stroke: '#8b98a8', grid: { stroke: '#223040', show: side === 3 } });
  const plotNE = new uPlot(plotOpts('ne', [{ label: 'N-E error (m)', stroke: '#ffd24a', scale: 'm' }], { m: { auto: true } }, [ax('m', 3, 'm')]), [[], []], $('plot-ne'));
  const plotDY = new uPlot(plotOpts('dy', [
    { label: 'depth error (m)', stroke: '#6fc3ff', scale: 'm' },
    { label: 'heading error (deg)', stroke: '#ff9f4a', scale: 'deg' }],
  { m: { auto: true }, deg: { auto: true } }, [ax('m', 3, 'm'), ax('deg', 1, 'deg')]), [[], [], []], $('plot-dy'));
  // The layout follows the window's height (1400 x 900 window: about 1400 x 760 of page): the plan
  // view is as large a square as fits above the depth view, the two plots share what the right
  // column has left, so that nothing of the main state needs scrolling.
  let plotH = PLOT_H;
  function fitLayout() {
    const vh = window.innerHeight;
    const planLegend = cv.parentElement.querySelector('.legend');
    planLegend.style.maxWidth = '320px'; // measured at the smallest size (at most as many lines), then
    // as wide as the canvas: it wraps under it and never widens the panel
    const planChrome = cv.parentElement.offsetHeight - cv.offsetHeight;
    const depthPanel = dcv.parentElement.offsetHeight + 8;
    const top = $('left').getBoundingClientRect().top;
    const size = Math.round(Math.min(Math.max(vh - top - 8 - planChrome - 8 - depthPanel, 320), 640));
    planLegend.style.maxWidth = size + 'px';
    if (cv.width !== size) {
      cv.width = size; cv.height = size; cv.style.width = size + 'px'; cv.style.height = size + 'px';
      dcv.width = size; dcv.style.width = size + 'px'; dcv.style.height = dcv.height + 'px';
    }
    const w = Math.max($('right').clientWidth - 18, 300);
    plotNE.setSize({ width: w, height: plotH }); plotDY.setSize({ width: w, height: plotH });
    const used = $('right').lastElementChild.getBoundingClientRect().bottom + 8;
    const fixed = used - plotNE.root.offsetHeight - plotDY.root.offsetHeight; // all but the plots
    const legend = plotNE.root.offsetHeight - plotH;
    plotH = Math.round(Math.min(Math.max((vh - fixed) / 2 - legend, 60), 170));
    plotNE.setSize({ width: w, height: plotH }); plotDY.setSize({ width: w, height: plotH });
    if (app.state) { drawPlan(app.state); drawDepth(app.state); }
  }
  window.addEventListener('resize', fitLayout);
  function updatePlots() { // the errors with DP on, over the last WINDOW_S
    const a = app.samples;
    const t1 = a.length ? a[a.length - 1][0] : 0;
    const rows = a.filter((r) => r[9] === 1 && r[0] >= t1 - WINDOW_S);
    const col = (k) => rows.map((r) => r[k]);
    plotNE.setData([col(0), col(6)]);
    plotDY.setData([col(0), col(7), col(8)]);
  }
  app.plotRows = () => app.samples.filter((r) => r[9] === 1).length;

  // ------------------------------------------------------------------ depth view (depth vs time)
  const dcv = $('depth'), dctx = dcv.getContext('2d');
  $('depth-window').textContent = WINDOW_S;
  function drawDepth(s) {
    const W = dcv.width, H = dcv.height, L = 40, R = 56, T = 8, B = 18;
    dctx.clearRect(0, 0, W, H);
    const a = app.samples;
    if (!a.length) return;
    const t1 = a[a.length - 1][0], t0 = t1 - WINDOW_S;
    const rows = a.filter((r) => r[0] >= t0);
    let lo = Infinity, hi = -Infinity;
    rows.forEach((r) => { [r[3], r[5]].forEach((v) => { if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }); });
    if (!isFinite(lo)) return;
    const mid = (lo + hi) / 2, half = Math.max((hi - lo) / 2 * 1.15, 0.5); // at least 1 m shown
    lo = mid - half; hi = mid + half;
    const x = (t) => L + (t - t0) / WINDOW_S * (W - L - R);
    const y = (d) => T + (d - lo) / (hi - lo) * (H - T - B); // depth grows downwards
    // grid and labels
    const span = hi - lo, step = span > 20 ? 5 : (span > 8 ? 2 : (span > 3 ? 1 : (span > 1.2 ? 0.5 : 0.2)));
    dctx.strokeStyle = '#173a52'; dctx.fillStyle = '#4c6b82'; dctx.font = '10px sans-serif'; dctx.lineWidth = 1;
    for (let d = Math.ceil(lo / step) * step; d <= hi; d += step) {
      const yy = y(d); dctx.beginPath(); dctx.moveTo(L, yy); dctx.lineTo(W - R, yy); dctx.stroke();
      dctx.fillText(`${+d.toFixed(1)} m`, 2, yy + 3);
    }
    for (let t = Math.ceil(t0 / 20) * 20; t <= t1; t += 20) {
      const xx = x(t); dctx.beginPath(); dctx.moveTo(xx, T); dctx.lineTo(xx, H - B); dctx.stroke();
      dctx.fillText(`${t.toFixed(0)} s`, xx - 10, H - 5);
    }
    const cage = app.hello ? app.hello.cage : null; // the surface and the cage's bottom, if in view
    [[0, 'surface'], [cage ? cage.depth_m : null, 'cage bottom']].forEach(([d, lbl]) => {
      if (d === null || d < lo || d > hi) return;
      dctx.strokeStyle = '#5fa8d3'; dctx.lineWidth = 2; dctx.beginPath(); dctx.moveTo(L, y(d)); dctx.lineTo(W - R, y(d)); dctx.stroke();
      dctx.fillStyle = '#5fa8d3'; dctx.fillText(lbl, W - R - 60, y(d) - 3);
    });
    const path = (k, color, dash) => {
      dctx.strokeStyle = color; dctx.lineWidth = 2; dctx.setLineDash(dash); dctx.beginPath();
      let pen = false;
      rows.forEach((r) => { if (r[k] === null) { pen = false; return; } if (pen) dctx.lineTo(x(r[0]), y(r[k])); else dctx.moveTo(x(r[0]), y(r[k])); pen = true; });
      dctx.stroke(); dctx.setLineDash([]);
    };
    path(5, '#ff6b6b', [6, 4]);
    path(3, '#ffd24a', []);
    const last = rows[rows.length - 1];
    dctx.font = '11px sans-serif';
    dctx.fillStyle = '#ffd24a'; dctx.fillText(`${last[3].toFixed(2)} m`, W - R + 4, y(last[3]) + 4);
    if (last[5] !== null) { dctx.fillStyle = '#ff6b6b'; dctx.fillText(`sp ${last[5].toFixed(2)}`, W - R + 4, y(last[5]) + (last[5] > last[3] ? 14 : -6)); }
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
      const tb = document.querySelector('#sensors tbody'), n0 = tb.rows.length;
      tb.innerHTML = rows.join('');
      if (tb.rows.length !== n0) fitLayout(); // the health panel changed its height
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
  function latencyText() { // see LAT_WARMUP_MS above: no p95 over too few or start-up samples
    const now = nowMs();
    const w = app.lat.win;
    while (w.length && w[0][0] < now - LAT_WINDOW_MS) w.shift();
    const v = w.map((p) => p[1]);
    if (v.length < LAT_MIN_P50) return `collecting (${v.length} msgs)`;
    const p50 = `p50 ${pct(v, 50).toFixed(1)} ms`;
    if (v.length < LAT_MIN_P95) return `${p50}; p95 from ${LAT_MIN_P95} msgs (${v.length})`;
    return `${p50}, p95 ${pct(v, 95).toFixed(1)} ms (last ${LAT_WINDOW_MS / 1000} s, ${v.length} msgs)`;
  }
  app.latencyText = latencyText;

  // ------------------------------------------------------------------ the net (issue 28)
  // net/coverage (console_net.NetView.map_message): width x height cells, cell k = j * width + i
  // (i: azimuth, j: depth), as bits (most significant first); the panel shows once a net topic
  // has come (a run without the forward DVL never shows it).
  const ncv = $('coverage'), nctx = ncv.getContext('2d');
  app.coverage = null; app.coverageDrawn = 0;
  let lastNetDraw = 0;
  function onCoverage(m) {
    const raw = atob(m.bits), n = m.width * m.height, cells = new Uint8Array(n);
    for (let k = 0; k < n; k++) cells[k] = (raw.charCodeAt(k >> 3) >> (7 - (k & 7))) & 1;
    const off = document.createElement('canvas'); off.width = m.width; off.height = m.height;
    const c2 = off.getContext('2d'), im = c2.createImageData(m.width, m.height);
    for (let k = 0; k < n; k++) {
      const rgb = cells[k] ? [63, 191, 111] : [16, 44, 62];
      im.data[4 * k] = rgb[0]; im.data[4 * k + 1] = rgb[1]; im.data[4 * k + 2] = rgb[2]; im.data[4 * k + 3] = 255;
    }
    c2.putImageData(im, 0, 0);
    m.cells = cells; m.seen = cells.reduce((a, b) => a + b, 0); m.image = off;
    app.coverage = m;
    showNet(); drawCoverage(app.state);
  }
  function showNet() {
    const p = $('net-panel');
    if (!p.hidden) return;
    p.hidden = false;
    ncv.width = Math.max($('right').clientWidth - 18, 300); ncv.style.width = ncv.width + 'px';
    fitLayout();
  }
  function drawNet(s) {
    const n = s.net;
    if (!n && !app.coverage) return;
    showNet();
    const lock = $('net-lock'), on = !!(n && n.locked);
    if (lock.dataset.on !== String(on)) { lock.dataset.on = String(on); lock.textContent = on ? 'locked' : 'no lock'; }
    setText($('net-dist'), n && n.distance_m !== null ? `d ${n.distance_m.toFixed(2)} m, ${n.rel_heading_deg >= 0 ? '+' : ''}${n.rel_heading_deg.toFixed(1)}\u00b0` : 'd ?');
    const f = n && n.fraction !== null ? n.fraction : (app.coverage ? app.coverage.fraction : null);
    setText($('net-frac'), f !== null ? `coverage ${(100 * f).toFixed(1)} %` : 'coverage ?');
    const now = performance.now();
    if (now - lastNetDraw > 250) { lastNetDraw = now; drawCoverage(s); }
  }
  function drawCoverage(s) {
    const m = app.coverage, W = ncv.width, H = ncv.height, L = 34, R = 6, T = 4, B = 14;
    nctx.clearRect(0, 0, W, H);
    if (!m) return;
    nctx.imageSmoothingEnabled = false;
    nctx.drawImage(m.image, L, T, W - L - R, H - T - B);
    const az1 = m.az0_deg + m.width * m.az_step_deg, d1 = m.depth0_m + m.height * m.depth_step_m;
    nctx.fillStyle = '#8b98a8'; nctx.font = '10px sans-serif';
    nctx.fillText(`${+m.az0_deg.toFixed(0)}\u00b0`, L, H - 3);
    nctx.fillText(`${+az1.toFixed(0)}\u00b0 azimuth`, W - R - 62, H - 3);
    nctx.fillText(`${+m.depth0_m.toFixed(1)} m`, 0, T + 9);
    nctx.fillText(`${+d1.toFixed(1)} m`, 0, H - B);
    const cage = app.hello ? app.hello.cage : null;
    if (s && s.est && cage) { // the vehicle: its azimuth from the cage centre and its depth
      let az = Math.atan2(s.est.e - cage.center_e, s.est.n - cage.center_n) * 180 / Math.PI;
      while (az < m.az0_deg) az += 360;
      while (az >= m.az0_deg + 360) az -= 360;
      if (az <= az1 && s.est.d >= m.depth0_m && s.est.d <= d1) {
        const x = L + (az - m.az0_deg) / (az1 - m.az0_deg) * (W - L - R);
        const y = T + (s.est.d - m.depth0_m) / (d1 - m.depth0_m) * (H - T - B);
        nctx.fillStyle = '#ffd24a'; nctx.beginPath(); nctx.arc(x, y, 3, 0, 2 * Math.PI); nctx.fill();
      }
    }
    app.coverageDrawn += 1;
  }

  fitLayout();
  connect();
})();
