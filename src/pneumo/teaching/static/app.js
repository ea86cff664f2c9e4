// pneumo teaching page: choose a scenario, edit it, run it, watch the cut-away and the scopes.
// Plain browser JavaScript, no build step; uPlot (vendored, MIT) draws the scopes.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const SVG = "http://www.w3.org/2000/svg";
  // viridis at ten stops: the colour map of `pneumo animate` (teaching/animation.py CMAP)
  const VIRIDIS = ["#440154", "#482878", "#3e4989", "#31688e", "#26828e", "#1f9e89",
    "#35b779", "#6ece58", "#b5de2b", "#fde725"].map((h) => [1, 3, 5].map(
    (i) => parseInt(h.slice(i, i + 2), 16)));

  const state = {
    scenario: null, form: null, run: null, overrides: [], t: 0, playing: false,
    lastFrame: null, plots: [], svg: null, norm: [1, 8], frames: 0, seq: 0,
  };

  function colour(bar) {
    const [lo, hi] = state.norm;
    const u = Math.min(1, Math.max(0, (bar - lo) / (hi - lo))) * (VIRIDIS.length - 1);
    const k = Math.min(VIRIDIS.length - 2, Math.floor(u));
    const f = u - k;
    const c = VIRIDIS[k].map((v, i) => Math.round(v + f * (VIRIDIS[k + 1][i] - v)));
    return `rgb(${c[0]},${c[1]},${c[2]})`;
  }

  function interp(ts, ys, t) {
    // ys at time t, ts ascending (an event repeats a time): binary search
    const n = ts.length;
    if (t <= ts[0]) return ys[0];
    if (t >= ts[n - 1]) return ys[n - 1];
    let lo = 0, hi = n - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] <= t) lo = mid; else hi = mid;
    }
    const dt = ts[hi] - ts[lo];
    return dt > 0 ? ys[lo] + (ys[hi] - ys[lo]) * (t - ts[lo]) / dt : ys[hi];
  }

  function setStatus(text, isError) {
    const el = $("status");
    el.textContent = text;
    el.classList.toggle("error", !!isError);
  }

  async function getJSON(url, options) {
    const response = await fetch(url, options);
    let body = null;
    try { body = await response.json(); } catch (e) { body = { error: response.statusText }; }
    return { status: response.status, ok: response.ok, body };
  }

  // ------------------------------------------------------------------ scenarios and form
  async function loadScenarios() {
    const { body } = await getJSON("/api/scenarios");
    const select = $("scenario");
    const groups = {};
    for (const s of body.scenarios) {
      if (!groups[s.group]) {
        groups[s.group] = document.createElement("optgroup");
        groups[s.group].label = s.group;
        select.appendChild(groups[s.group]);
      }
      const opt = document.createElement("option");
      opt.value = s.id;
      opt.textContent = s.id.split("/").pop() + (s.description ? " - " + s.description : "");
      opt.title = s.description;
      groups[s.group].appendChild(opt);
    }
    select.value = body.default;
    await loadForm(select.value);
  }

  const OPEN_GROUPS = ["simulation", "cylinder", "cylinder_single", "load"];

  function fieldRow(f) {
    const row = document.createElement("div");
    row.className = "field";
    row.dataset.key = f.key;
    const id = "f-" + f.key.replace(/[^A-Za-z0-9_]/g, "-");
    const label = document.createElement("label");
    label.htmlFor = id;
    label.textContent = f.name;
    label.title = f.key + (f.description ? ": " + f.description : "");
    let input;
    if (f.kind === "choice" || f.kind === "bool") {
      input = document.createElement("select");
      const choices = f.kind === "bool" ? ["true", "false"] : f.choices;
      if (f.value === "") choices.unshift("");
      for (const c of choices) {
        const opt = document.createElement("option");
        opt.value = c;
        opt.textContent = c === "" ? "(default)" : c;
        input.appendChild(opt);
      }
    } else {
      input = document.createElement("input");
      input.type = "text";
      input.placeholder = f.optional ? "(default)" : "";
    }
    input.id = id;
    input.name = f.key;
    input.value = f.value;
    input.dataset.initial = f.value;
    input.addEventListener("change", () => check());
    input.addEventListener("input", () => {
      input.classList.toggle("changed", input.value.trim() !== input.dataset.initial);
      row.classList.remove("invalid");
      const err = row.querySelector(".field-error");
      if (err) err.remove();
    });
    row.append(label, input);
    if (f.kind === "quantity" || f.kind === "number" || f.kind === "integer") {
      const unit = document.createElement("span");
      unit.className = "unit";
      const si = f.si_unit && f.si_unit !== "-" ? `SI ${f.si_unit}` : "no unit";
      const shown = f.display_unit && f.display_unit !== f.si_unit ? `, e.g. in ${f.display_unit}` : "";
      unit.textContent = `[${si}${shown}] allowed: ${f.range}`;
      row.appendChild(unit);
    }
    return row;
  }

  async function loadForm(id) {
    state.scenario = id;
    const form = $("form");
    form.textContent = "";
    $("form-error").hidden = true;
    const { ok, body } = await getJSON("/api/schema?scenario=" + encodeURIComponent(id));
    if (!ok) { showError(body); return; }
    state.form = body.form;
    $("description").textContent = body.form.description || body.form.name;
    for (const g of body.form.groups) {
      if (!g.fields.length) continue;
      const details = document.createElement("details");
      details.open = OPEN_GROUPS.includes(g.title) || OPEN_GROUPS.includes(g.type);
      const summary = document.createElement("summary");
      summary.textContent = g.title + " ";
      if (g.type) {
        const small = document.createElement("small");
        small.textContent = "(" + g.type + ")";
        summary.appendChild(small);
      }
      details.appendChild(summary);
      for (const f of g.fields) details.appendChild(fieldRow(f));
      form.appendChild(details);
    }
  }

  function overrides() {
    const out = [];
    for (const el of $("form").querySelectorAll("input, select")) {
      const value = el.value.trim();
      if (value !== el.dataset.initial && value !== "") out.push(`${el.name}=${value}`);
    }
    return out;
  }

  async function check() {
    // the form's values checked by the server as on the command line, without a run;
    // an answer that arrives after a newer check or a run began is dropped
    const mine = ++state.seq;
    const { ok, body } = await getJSON("/api/validate", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ scenario: state.scenario, overrides: overrides() }),
    });
    if (mine !== state.seq) return;
    clearErrors();
    if (ok && body.ok) { setStatus("values accepted: press Run"); return; }
    showError(body);
  }

  function clearErrors() {
    $("form-error").hidden = true;
    for (const row of document.querySelectorAll(".field.invalid")) {
      row.classList.remove("invalid");
      const err = row.querySelector(".field-error");
      if (err) err.remove();
    }
  }

  function showError(body) {
    const message = body.error || "the request failed";
    setStatus("error", true);
    let row = null;
    if (body.key) {
      for (const r of document.querySelectorAll(".field")) {
        if (body.key === r.dataset.key || body.key.startsWith(r.dataset.key + ".")) row = r;
      }
    }
    if (row) {
      row.classList.add("invalid");
      const err = document.createElement("div");
      err.className = "field-error";
      err.setAttribute("role", "alert");
      err.textContent = message;
      row.appendChild(err);
      const details = row.closest("details");
      if (details) details.open = true;
      row.querySelector("input, select").focus();
    } else {
      const box = $("form-error");
      box.textContent = message;
      box.hidden = false;
    }
  }

  // ------------------------------------------------------------------ run and downloads
  async function run() {
    state.seq += 1;
    clearErrors();
    pause();
    const sent = overrides();
    setStatus("running...");
    $("run").disabled = true;
    const started = performance.now();
    try {
      const { ok, body } = await getJSON("/api/run", {
        method: "POST", headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ scenario: state.scenario, overrides: sent }),
      });
      if (!ok) { showError(body); return; }
      state.run = body;
      state.overrides = sent;
      const ms = performance.now() - started;
      setStatus(`ran ${body.data.name}: ${body.samples} samples, simulated in ` +
        `${(body.elapsed_s * 1e3).toFixed(0)} ms, answered in ${ms.toFixed(0)} ms`);
      show(body);
      $("download-csv").disabled = false;
    } catch (e) {
      setStatus("the server did not answer: " + e, true);
    } finally {
      $("run").disabled = false;
    }
  }

  async function download(url, fallback) {
    clearErrors();
    const sent = url === "/api/csv" && state.run ? state.overrides : overrides();
    const response = await fetch(url, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ scenario: state.scenario, overrides: sent }),
    });
    if (!response.ok) { showError(await response.json()); return; }
    const blob = await response.blob();
    const match = /filename="([^"]+)"/.exec(response.headers.get("Content-Disposition") || "");
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = match ? match[1] : fallback;
    document.body.appendChild(a);
    a.click();
    setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  }

  // ------------------------------------------------------------------ the cut-away (SVG, mm)
  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  function buildCutaway(data) {
    const svg = $("cutaway");
    svg.textContent = "";
    const g = data.geometry;
    const b = g.bore * 1e3, s = g.stroke * 1e3, r = g.rod * 1e3;
    const w = Math.max(0.08 * b, 4), pt = Math.max(0.2 * b, 8), load = Math.max(0.8 * b, 30);
    const rodLen = s + w + 0.3 * b;
    const valve = data.valve;
    const vy = b / 2 + w + 1.3 * b; // the valve below the barrel (SVG y points down)
    const xMin = -w - 0.8 * b, xMax = 2 * s + pt + 2 * w + 0.3 * b + load + 10;
    const yMin = -0.9 * b, yMax = vy + 1.3 * b;
    svg.setAttribute("viewBox", `${xMin} ${yMin} ${xMax - xMin} ${yMax - yMin}`);
    const steel = "#8a8f96";
    const parts = {};
    el("rect", { x: -w, y: -b / 2 - w, width: s + pt + 2 * w, height: w, fill: steel }, svg);
    el("rect", { x: -w, y: b / 2, width: s + pt + 2 * w, height: w, fill: steel }, svg);
    el("rect", { x: -w, y: -b / 2, width: w, height: b, fill: steel }, svg);
    el("rect", { x: s + pt, y: -b / 2, width: w, height: (b - r) / 2, fill: steel }, svg);
    el("rect", { x: s + pt, y: r / 2, width: w, height: (b - r) / 2, fill: steel }, svg);
    parts.A = el("rect", { id: "chamber-A", x: 0, y: -b / 2, width: 0, height: b }, svg);
    parts.B = el("rect", { id: "chamber-B", x: pt, y: -b / 2, width: s, height: b }, svg);
    parts.piston = el("rect", { id: "piston", x: 0, y: -b / 2, width: pt, height: b,
      fill: "#444a52" }, svg);
    parts.rod = el("rect", { id: "rod", x: pt, y: -r / 2, width: rodLen, height: r,
      fill: "#b8bec6", stroke: "#444a52", "stroke-width": 0.8 }, svg);
    parts.load = el("g", { id: "load" }, svg);
    el("rect", { x: 0, y: -0.7 * b, width: load, height: 1.4 * b, fill: "#c8843a",
      stroke: "#6b4218", "stroke-width": 1 }, parts.load);
    const mass = el("text", { x: load / 2, y: 0, "text-anchor": "middle",
      "dominant-baseline": "middle", fill: "#fff", "font-size": 0.22 * b,
      "font-weight": "bold" }, parts.load);
    mass.textContent = `${+g.mass.toPrecision(4)} kg`;
    parts.labelA = el("text", { "text-anchor": "middle", "dominant-baseline": "middle",
      fill: "#fff", "font-size": 0.25 * b, "font-weight": "bold" }, svg);
    parts.labelA.textContent = "A";
    parts.labelB = el("text", { "text-anchor": "middle", "dominant-baseline": "middle",
      fill: "#fff", "font-size": 0.2 * b, "font-weight": "bold" }, svg);
    parts.labelB.textContent = "B";
    parts.valve = [];
    if (valve) {
      const n = valve.positions.length;
      const box = Math.min(1.3 * b, (s + pt) / n * 0.8);
      const x0 = (s + pt) / 2 - n * box / 2;
      for (const xp of [0.15 * (s + pt), 0.85 * (s + pt)]) {
        el("line", { x1: xp, x2: xp, y1: b / 2 + w, y2: vy, stroke: "#555",
          "stroke-width": 1.5 }, svg);
      }
      valve.positions.forEach((pos, k) => {
        const rect = el("rect", { x: x0 + k * box, y: vy, width: box, height: 0.8 * b,
          fill: "#fff", stroke: "#222", "stroke-width": 1.2, "data-position": pos }, svg);
        const t = el("text", { x: x0 + (k + 0.5) * box, y: vy + 0.4 * b, "text-anchor": "middle",
          "dominant-baseline": "middle", "font-size": 0.18 * b }, svg);
        t.textContent = pos;
        parts.valve.push(rect);
      });
      const name = el("text", { x: x0 + n * box / 2, y: vy + 1.05 * b, "text-anchor": "middle",
        "dominant-baseline": "middle", "font-size": 0.18 * b }, svg);
      name.textContent = `${valve.name} (${valve.type})`;
    }
    // colour bar in bar abs
    const defs = el("defs", {}, svg);
    const grad = el("linearGradient", { id: "viridis" }, defs);
    VIRIDIS.forEach((c, k) => el("stop", { offset: k / (VIRIDIS.length - 1),
      "stop-color": `rgb(${c})` }, grad));
    const cbX = s + pt + 2 * w + 0.3 * b, cbW = xMax - cbX - 0.4 * b, cbY = vy + 0.2 * b;
    el("rect", { x: cbX, y: cbY, width: cbW, height: 0.25 * b, fill: "url(#viridis)" }, svg);
    const [lo, hi] = state.norm;
    for (let k = 0; k <= 4; k++) {
      const tick = el("text", { x: cbX + k * cbW / 4, y: cbY + 0.5 * b, "text-anchor": "middle",
        "font-size": 0.16 * b }, svg);
      tick.textContent = (lo + k * (hi - lo) / 4).toFixed(1);
    }
    const cbLabel = el("text", { x: cbX + cbW / 2, y: cbY - 0.1 * b, "text-anchor": "middle",
      "font-size": 0.17 * b }, svg);
    cbLabel.textContent = "chamber pressure [bar abs]";
    state.svg = { parts, b, s, w, pt, r, load, rodLen };
  }

  function valveActivation(t) {
    const d = state.run.data;
    if (!d.valve) return [];
    return d.valve.activation.map((row) => interp(d.t, row, t));
  }

  function drawAt(t) {
    const run = state.run;
    if (!run) return;
    const d = run.data, v = state.svg, p = v.parts;
    state.t = t;
    const x = Math.min(v.s, Math.max(0, interp(d.t, d.x, t) * 1e3));
    const pa = interp(d.t, d.pA, t) / 1e5, pb = interp(d.t, d.pB, t) / 1e5;
    const speed = interp(d.t, d.v, t);
    p.A.setAttribute("width", x);
    p.A.setAttribute("fill", colour(pa));
    p.B.setAttribute("x", x + v.pt);
    p.B.setAttribute("width", v.s - x);
    p.B.setAttribute("fill", colour(pb));
    p.piston.setAttribute("x", x);
    p.rod.setAttribute("x", x + v.pt);
    p.load.setAttribute("transform", `translate(${x + v.pt + v.rodLen},0)`);
    p.labelA.setAttribute("x", x / 2);
    p.labelA.setAttribute("y", 0);
    p.labelA.style.display = x > 0.08 * v.s ? "" : "none";
    p.labelB.setAttribute("x", x + v.pt + (v.s - x) / 2);
    p.labelB.setAttribute("y", -(v.r + v.b) / 4);
    p.labelB.style.display = v.s - x > 0.08 * v.s ? "" : "none";
    let valveText = "";
    if (d.valve) {
      const act = valveActivation(t);
      act.forEach((a, k) => p.valve[k].setAttribute("fill",
        `rgb(${Math.round(255 * (1 - 0.55 * a))},${Math.round(255 * (1 - 0.15 * a))},` +
        `${Math.round(255 * (1 - 0.55 * a))})`));
      const k = act.indexOf(Math.max(...act));
      valveText = act[k] > 0.99 ? `valve ${d.valve.positions[k]}` : "valve switching";
    }
    $("cutaway").dataset.t = t.toFixed(4);
    $("readout").textContent = `t = ${t.toFixed(3)} s   x = ${x.toFixed(1)} mm   ` +
      `speed ${speed >= 0 ? "+" : ""}${speed.toFixed(2)} m/s   A ${pa.toFixed(2)} bar abs   ` +
      `B ${pb.toFixed(2)} bar abs   ${valveText}`;
    $("time").textContent = `t = ${t.toFixed(3)} s`;
    const tEnd = d.t[d.t.length - 1];
    $("scrub").value = Math.round(1000 * t / tEnd);
    for (const u of state.plots) placeCursor(u, t);
    state.frames += 1;
  }

  // ------------------------------------------------------------------ scopes (uPlot)
  function placeCursor(u, t) {
    const line = u.root.querySelector(".time-cursor");
    if (!line) return;
    const left = u.valToPos(t, "x");
    const inside = t >= u.scales.x.min && t <= u.scales.x.max;
    line.style.display = inside ? "" : "none";
    line.style.left = `${left}px`;
  }

  function makePlot(target, title, series, data, yLabel) {
    const width = Math.max(300, $("stage").clientWidth - 30);
    const opts = {
      title, width, height: 200,
      cursor: { sync: { key: "pneumo" }, drag: { x: true, y: false } },
      scales: { x: { time: false } },
      axes: [{ label: "time [s]" }, { label: yLabel, size: 60 }],
      series: [{ label: "t [s]", value: (u, v) => v == null ? "-" : v.toFixed(4) }, ...series],
      // keep the animation's time cursor in place when a scope zooms
      hooks: { setScale: [(u) => placeCursor(u, state.t)] },
    };
    const u = new uPlot(opts, data, target);
    const line = document.createElement("div");
    line.className = "time-cursor";
    u.over.appendChild(line);
    u.over.addEventListener("click", () => {
      if (u.select.width > 2 || u.cursor.left == null || u.cursor.left < 0) return;
      pause();
      drawAt(Math.max(0, u.posToVal(u.cursor.left, "x")));
    });
    return u;
  }

  function show(body) {
    const d = body.data;
    let lo = Infinity, hi = -Infinity;
    for (const series of [d.pA, d.pB, ...Object.values(d.extra)]) {
      for (const v of series) { if (v < lo) lo = v; if (v > hi) hi = v; }
    }
    lo /= 1e5;
    hi /= 1e5;
    state.norm = [Math.floor(lo * 2) / 2, Math.max(Math.ceil(hi * 2) / 2, lo + 0.5)];
    buildCutaway(d);
    for (const u of state.plots) u.destroy();
    $("scope-p").textContent = "";
    $("scope-x").textContent = "";
    const bar = (a) => a.map((v) => v / 1e5);
    const fmt = (digits) => (u, v) => v == null ? "-" : v.toFixed(digits);
    const pSeries = [
      { label: "chamber A [bar abs]", stroke: "#1f77b4", width: 1.5, value: fmt(3) },
      { label: "chamber B [bar abs]", stroke: "#d62728", width: 1.5, value: fmt(3) },
    ];
    const pData = [d.t, bar(d.pA), bar(d.pB)];
    if (d.extra.p_regulator) {
      pSeries.push({ label: "regulator outlet [bar abs]", stroke: "#7f7f7f", width: 1,
        dash: [5, 4], value: fmt(3) });
      pData.push(bar(d.extra.p_regulator));
    }
    state.plots = [
      makePlot($("scope-p"), "chamber pressures", pSeries, pData, "pressure [bar abs]"),
      makePlot($("scope-x"), "piston position",
        [{ label: "position [mm]", stroke: "#2ca02c", width: 1.5, value: fmt(1) }],
        [d.t, d.x.map((v) => v * 1e3)], "position [mm]"),
    ];
    const rows = [
      ["piston starts to move", body.metrics.t_move, 1e3, "ms"],
      ["reaches an end stop", body.metrics.t_stroke_end, 1e3, "ms"],
      ["extension stroke time", body.metrics.t_extend, 1e3, "ms"],
      ["retraction stroke time", body.metrics.t_retract, 1e3, "ms"],
      ["peak speed", body.metrics.v_max, 1, "m/s"],
      ["air consumed", body.metrics.air_nl, 1, "NL"],
    ];
    const table = $("metrics");
    table.textContent = "";
    for (const [label, value, scale, unit] of rows) {
      const tr = table.insertRow();
      tr.insertCell().textContent = label;
      tr.insertCell().textContent = value == null ? "-" : `${+(value * scale).toPrecision(4)} ${unit}`;
    }
    $("play").disabled = false;
    $("scrub").disabled = false;
    drawAt(0);
  }

  // ------------------------------------------------------------------ playback
  function tick(now) {
    if (!state.playing) return;
    const d = state.run.data;
    const tEnd = d.t[d.t.length - 1];
    const speed = parseFloat($("speed").value);
    const dt = state.lastFrame == null ? 0 : (now - state.lastFrame) / 1000;
    state.lastFrame = now;
    const t = Math.min(tEnd, state.t + dt * speed);
    drawAt(t);
    if (t >= tEnd) { pause(); return; }
    requestAnimationFrame(tick);
  }

  function play() {
    if (!state.run) return;
    const d = state.run.data;
    if (state.t >= d.t[d.t.length - 1]) state.t = 0;
    state.playing = true;
    state.lastFrame = null;
    $("play").textContent = "Pause";
    requestAnimationFrame(tick);
  }

  function pause() {
    state.playing = false;
    $("play").textContent = "Play";
  }

  function init() {
    $("scenario").addEventListener("change", (e) => loadForm(e.target.value));
    $("run").addEventListener("click", run);
    $("form").addEventListener("submit", (e) => { e.preventDefault(); run(); });
    $("play").addEventListener("click", () => (state.playing ? pause() : play()));
    $("scrub").addEventListener("input", (e) => {
      pause();
      const d = state.run.data;
      drawAt(d.t[d.t.length - 1] * e.target.value / 1000);
    });
    $("download-csv").addEventListener("click", () => download("/api/csv", "run.csv"));
    $("download-toml").addEventListener("click", () => download("/api/scenario", "scenario.toml"));
    window.addEventListener("resize", () => {
      const width = Math.max(300, $("stage").clientWidth - 30);
      for (const u of state.plots) u.setSize({ width, height: 200 });
    });
    loadScenarios().then(() => setStatus("ready: press Run"));
  }

  // for the end-to-end tests and the curious: the page's state, and a seek
  window.pneumoPage = { state, seek: (t) => { pause(); drawAt(t); }, play, pause };
  init();
})();
