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
    preview: false, previewSeq: 0,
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

  const OPEN_GROUPS = ["simulation", "cylinder", "cylinder_single", "load", "control"];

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
    input.dataset.kind = f.kind;
    if (f.kind === "timeline") {
      input.dataset.item = f.item;
      input.placeholder = f.example;
    }
    input.addEventListener("change", () => check());
    input.addEventListener("input", () => {
      input.classList.toggle("changed", input.value.trim() !== input.dataset.initial);
      row.classList.remove("invalid");
      const err = row.querySelector(".field-error");
      if (err) err.remove();
    });
    row.append(label, input);
    if (f.kind === "timeline") {
      const unit = document.createElement("span");
      unit.className = "unit";
      unit.textContent = f.description;
      row.appendChild(unit);
    }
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
    pause();
    state.run = null;
    state.preview = false;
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
    await preview();
  }

  // the circuit and the cylinder at rest before any run: the plant at t = 0, nothing run
  async function preview() {
    const seq = ++state.previewSeq;
    const { ok, body } = await getJSON("/api/preview", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ scenario: state.scenario, overrides: [] }),
    });
    // dropped when another scenario was chosen meanwhile, or a run answered first
    if (!ok || seq !== state.previewSeq || (state.run && !state.preview)) return;
    pause();
    state.run = body;
    show(body);
    state.preview = true;
    for (const u of state.plots) u.destroy();
    state.plots = [];
    for (const id of ["scope-p", "scope-x", "scope-c"]) $(id).textContent = "";
    $("play").disabled = true;
    $("scrub").disabled = true;
    $("download-csv").disabled = true;
  }

  // "0 s: extend; 1 s: retract" as the TOML array of a schedule's switches or set-points
  function timelineToml(text, item) {
    const entries = [];
    for (const part of text.split(";").map((p) => p.trim()).filter((p) => p)) {
      const at = part.indexOf(":");
      if (at < 0) throw new Error(`'${part}': write time: ${item}, e.g. 0.5 s: ...`);
      const t = part.slice(0, at).trim(), v = part.slice(at + 1).trim();
      const toml = (x) => (/^[-+]?[0-9.]+(e[-+]?[0-9]+)?$/i.test(x) ? x : JSON.stringify(x));
      entries.push(`{ t = ${toml(t)}, ${item} = ${toml(v)} }`);
    }
    return `[${entries.join(", ")}]`;
  }

  function overrides() {
    const out = [];
    for (const el of $("form").querySelectorAll("input, select")) {
      const value = el.value.trim();
      if (value === el.dataset.initial.trim()) continue;
      if (el.dataset.kind === "timeline") {
        try {
          out.push(`${el.name}=${timelineToml(value, el.dataset.item)}`);
        } catch (e) {
          throw Object.assign(e, { key: el.name });
        }
      } else if (value !== "") out.push(`${el.name}=${value}`);
    }
    return out;
  }

  function safeOverrides() {
    // the overrides, or null after showing why a field cannot be read
    try { return overrides(); } catch (e) {
      showError({ error: e.message, key: e.key || "" });
      return null;
    }
  }

  async function check() {
    // the form's values checked by the server as on the command line, without a run;
    // an answer that arrives after a newer check or a run began is dropped
    const mine = ++state.seq;
    clearErrors();
    const sent = safeOverrides();
    if (sent === null) return;
    const { ok, body } = await getJSON("/api/validate", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ scenario: state.scenario, overrides: sent }),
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

  // "--set: components.cylinder.bore = 80: ... write the unit, e.g. '80 mm'" said as the
  // page says it: "Bore: 80 needs a unit, e.g. 80 mm"
  function fieldMessage(row, message) {
    const m = /^--set: \S+ = (.*?): (.*)$/.exec(message);
    if (!m) return message;
    const label = row.querySelector("label").textContent;
    const value = m[1].replace(/^'(.*)'$/, "$1");
    const unit = /a bare number is in SI units: write the unit, e\.g\. '([^']+)'/.exec(m[2]);
    if (unit) return `${label}: ${value} needs a unit, e.g. ${unit[1]}`;
    return `${label}: ${value}: ${m[2]}`;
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
      err.textContent = fieldMessage(row, message);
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
    const sent = safeOverrides();
    if (sent === null) return;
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
      state.preview = false;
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
    const sent = url === "/api/csv" && state.run ? state.overrides : safeOverrides();
    if (sent === null) return;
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
    const vy = b / 2 + w; // the colour bar below the barrel (SVG y points down)
    const xMin = -w - 0.8 * b, xMax = 2 * s + pt + 2 * w + 0.3 * b + load + 10;
    const yMin = -0.9 * b, yMax = vy + 0.9 * b;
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
    // the air cushions: the stretch of stroke over which the spear shuts each end's bore
    [[0, (g.cushion_A || 0) * 1e3], [s + pt - (g.cushion_B || 0) * 1e3, (g.cushion_B || 0) * 1e3]]
      .forEach(([x0, len], k) => {
        if (len <= 0) return;
        for (const y of [-b / 2, b / 2 - 0.06 * b]) {
          el("rect", { class: "cushion", "data-end": k ? "B" : "A", x: x0, y, width: len,
            height: 0.06 * b, fill: "#d0d4d9", stroke: steel, "stroke-width": 0.5 }, svg);
        }
        const label = el("text", { x: x0 + len / 2, y: -b / 2 - w - 0.04 * b,
          "text-anchor": "middle", "font-size": 0.12 * b, fill: "#444a52" }, svg);
        label.textContent = "cushion";
      });
    parts.piston = el("rect", { id: "piston", x: 0, y: -b / 2, width: pt, height: b,
      fill: "#444a52" }, svg);
    parts.rod = el("rect", { id: "rod", x: pt, y: -r / 2, width: rodLen, height: r,
      fill: "#b8bec6", stroke: "#444a52", "stroke-width": 0.8 }, svg);
    parts.load = el("g", { id: "load" }, svg);
    el("rect", { x: 0, y: -0.7 * b, width: load, height: 1.4 * b, fill: "#c8843a",
      stroke: "#6b4218", "stroke-width": 1 }, parts.load);
    // the mass fits inside the load block, however small the load and long the number
    const massText = `${+g.mass.toPrecision(4)} kg`;
    const massSize = Math.min(0.22 * b, 0.9 * load / (0.72 * massText.length));
    const mass = el("text", { x: load / 2, y: 0, "text-anchor": "middle",
      "dominant-baseline": "middle", fill: "#fff", "font-size": massSize,
      "font-weight": "bold" }, parts.load);
    mass.textContent = massText;
    parts.labelA = el("text", { "text-anchor": "middle", "dominant-baseline": "middle",
      fill: "#fff", "font-size": 0.25 * b, "font-weight": "bold" }, svg);
    parts.labelA.textContent = "A";
    parts.labelB = el("text", { "text-anchor": "middle", "dominant-baseline": "middle",
      fill: "#fff", "font-size": 0.2 * b, "font-weight": "bold" }, svg);
    parts.labelB.textContent = "B";
    // colour bar in bar abs
    const defs = el("defs", {}, svg);
    const grad = el("linearGradient", { id: "viridis" }, defs);
    VIRIDIS.forEach((c, k) => el("stop", { offset: k / (VIRIDIS.length - 1),
      "stop-color": `rgb(${c})` }, grad));
    const cbX = s + pt + 2 * w + 0.3 * b, cbW = xMax - cbX - 0.4 * b, cbY = vy + 0.25 * b;
    el("rect", { x: cbX, y: cbY, width: cbW, height: 0.25 * b, fill: "url(#viridis)" }, svg);
    const [lo, hi] = state.norm;
    for (let k = 0; k <= 4; k++) {
      const tick = el("text", { x: cbX + k * cbW / 4, y: cbY + 0.5 * b, "text-anchor": "middle",
        "font-size": 0.16 * b }, svg);
      tick.textContent = (lo + k * (hi - lo) / 4).toFixed(1);
    }
    const cbLabel = el("text", { x: cbX + cbW / 2, y: cbY - 0.1 * b, "text-anchor": "middle",
      "font-size": 0.17 * b }, svg);
    cbLabel.textContent = "pressure [bar abs]: chambers and lines";
    state.svg = { parts, b, s, w, pt, r, load, rodLen };
  }

  // ------------------------------------------------------------------ the circuit diagram
  function nodes(svg, selector) { return Array.from(svg.querySelectorAll(selector)); }

  function buildDiagram(data) {
    const box = $("diagram");
    box.textContent = "";
    state.diagram = null;
    $("view").classList.remove("tall");
    const sch = data.schematic;
    if (!sch) return;
    box.innerHTML = sch.svg;
    const svg = box.querySelector("svg");
    const tall = parseFloat(svg.getAttribute("height")) > parseFloat(svg.getAttribute("width"));
    $("view").classList.toggle("tall", tall);
    const q = (v) => CSS.escape(v);
    state.diagram = {
      svg,
      sliders: Object.entries(sch.sliders).map(([key, values]) => ({
        values, nodes: nodes(svg, `g.slider[data-slider="${q(key)}"]`) })),
      pistons: Object.entries(sch.pistons).map(([cyl, values]) => ({
        values, nodes: nodes(svg, `g.piston[data-cylinder="${q(cyl)}"], ` +
          `g.follower[data-cylinder="${q(cyl)}"]`) })),
      lines: Object.entries(sch.pressures).map(([k, values]) => {
        const g = svg.querySelector(`g.connection[data-connection="${k}"]`);
        // the connection's lines, its dots, and the half of each pipe that ends on it
        const ends = (g.dataset.endpoints || "").split(" ").filter((e) => e).map((e) => {
          const at = e.lastIndexOf(".");
          return `g.component[data-name="${q(e.slice(0, at))}"] ` +
            `g.pipe-end[data-port="${q(e.slice(at + 1))}"] polyline`;
        });
        return { values, nodes: nodes(svg, [`g.connection[data-connection="${k}"] polyline.line`,
          `g.connection[data-connection="${k}"] circle.dot`, ...ends].join(", ")) };
      }),
      flows: sch.flows.map((f) => {
        const g = `g.connection[data-connection="${f.connection}"]`;
        const e = q(f.endpoint);
        return { dir: f.dir, into: svg.querySelector(`${g} polygon.flow-in[data-endpoint="${e}"]`),
          out: svg.querySelector(`${g} polygon.flow-out[data-endpoint="${e}"]`) };
      }),
    };
  }

  function indexAt(ts, t) {
    let lo = 0, hi = ts.length - 1;
    if (t <= ts[0]) return 0;
    if (t >= ts[hi]) return hi;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] <= t) lo = mid; else hi = mid;
    }
    return lo;
  }

  function drawDiagram(t) {
    const dd = state.diagram;
    if (!dd) return;
    const ts = state.run.data.t;
    const move = (items) => {
      for (const item of items) {
        const dx = interp(ts, item.values, t).toFixed(2);
        for (const n of item.nodes) n.setAttribute("transform", `translate(${dx},0)`);
      }
    };
    move(dd.sliders);
    move(dd.pistons);
    for (const line of dd.lines) {
      const c = colour(interp(ts, line.values, t));
      for (const n of line.nodes) {
        if (n.tagName === "circle") n.setAttribute("fill", c);
        else { n.setAttribute("stroke", c); n.setAttribute("stroke-width", "3.2"); }
      }
    }
    const k = indexAt(ts, t);
    for (const f of dd.flows) {
      if (f.into) f.into.setAttribute("visibility", f.dir[k] > 0 ? "visible" : "hidden");
      if (f.out) f.out.setAttribute("visibility", f.dir[k] < 0 ? "visible" : "hidden");
    }
    dd.svg.dataset.t = t.toFixed(4);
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
      const k = act.indexOf(Math.max(...act));
      valveText = act[k] > 0.99 ? `${d.valve.name} ${d.valve.positions[k]}` :
        `${d.valve.name} switching`;
    }
    drawDiagram(t);
    $("cutaway").dataset.t = t.toFixed(4);
    $("readout").textContent = `t = ${t.toFixed(3)} s  x = ${x.toFixed(1)} mm  ` +
      `v ${speed >= 0 ? "+" : ""}${speed.toFixed(2)} m/s  A ${pa.toFixed(2)}  ` +
      `B ${pb.toFixed(2)} bar abs  ${valveText}`;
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

  function commandSeries(body, ts) {
    // each commanded valve's position over time, as a step: the index of its position
    const byValve = {};
    for (const c of body.commands) (byValve[c.valve] = byValve[c.valve] || []).push(c);
    const valves = Object.keys(byValve);
    if (!valves.length) return null;
    const names = [];
    const series = [], data = [ts];
    const colours = ["#1f77b4", "#d62728", "#ff7f0e", "#8c564b"];
    valves.forEach((valve, k) => {
      const positions = body.positions[valve] || [];
      const offset = names.length;
      positions.forEach((p) => names.push(`${valve}: ${p}`));
      const list = byValve[valve].sort((a, b) => a.t - b.t);
      const values = ts.map((t) => {
        let pos = list[0].position;
        for (const c of list) { if (c.t <= t) pos = c.position; else break; }
        return offset + Math.max(0, positions.indexOf(pos));
      });
      series.push({ label: valve, stroke: colours[k % colours.length], width: 1.5,
        paths: uPlot.paths && uPlot.paths.stepped ? uPlot.paths.stepped({ align: 1 }) : undefined,
        value: (u, v) => (v == null ? "-" : names[Math.round(v)] || "-") });
      data.push(values);
    });
    return { series, data, names };
  }

  function makePlot(target, title, series, data, yLabel, categories) {
    const width = Math.max(300, $("stage").clientWidth - 30);
    const opts = {
      title, width, height: 200,
      cursor: { sync: { key: "pneumo" }, drag: { x: true, y: false } },
      scales: categories ? { x: { time: false },
        y: { range: [-0.5, categories.length - 0.5] } } : { x: { time: false } },
      axes: [{ label: "time [s]" }, categories ? {
        label: yLabel, size: 150, splits: () => categories.map((_, k) => k),
        values: (u, vals) => vals.map((v) => categories[v] || ""),
      } : { label: yLabel, size: 60 }],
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

  // text of an SVG at least MIN_TEXT_PX tall on the screen, however far it is scaled down
  // (a diagram and a cut-away read on a projector at 1024 px)
  const MIN_TEXT_PX = 11;
  function readable(svg) {
    if (!svg) return;
    const box = svg.viewBox && svg.viewBox.baseVal;
    const shown = svg.getBoundingClientRect().width;
    if (!box || !box.width || !shown) return;
    const unitsPerPx = box.width / shown;
    for (const t of svg.querySelectorAll("text")) {
      const size = parseFloat(t.getAttribute("font-size"));
      if (!size) continue;
      if (t.dataset.size === undefined) t.dataset.size = size;
      const want = Math.max(parseFloat(t.dataset.size), MIN_TEXT_PX * unitsPerPx);
      t.setAttribute("font-size", want.toFixed(2));
    }
  }

  function show(body) {
    const d = body.data;
    // the colour scale: the scenario's (the same for every run of it), or the teacher's
    state.scenarioNorm = [d.p_range[0] / 1e5, d.p_range[1] / 1e5];
    state.norm = teacherNorm() || state.scenarioNorm;
    $("p-lo").placeholder = state.scenarioNorm[0];
    $("p-hi").placeholder = state.scenarioNorm[1];
    buildCutaway(d);
    buildDiagram(d);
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
    const xSeries = [{ label: "position [mm]", stroke: "#2ca02c", width: 1.5, value: fmt(1) }];
    const xData = [d.t, d.x.map((v) => v * 1e3)];
    const control = body.control;
    if (control && control.dimension === "length") {
      xSeries.push({ label: "set-point [mm]", stroke: "#222", width: 1, dash: [6, 4],
        value: fmt(1) });
      xData.push(control.setpoint.map((v) => v * 1e3));
    }
    state.plots = [
      makePlot($("scope-p"), "chamber pressures", pSeries, pData, "pressure [bar abs]"),
      makePlot($("scope-x"), "piston position", xSeries, xData, "position [mm]"),
    ];
    $("scope-c").textContent = "";
    if (control && control.dimension !== "length" && control.dimension !== "none") {
      const unit = control.unit;
      const series = [{ label: `set-point [${unit}]`, stroke: "#222", width: 1, dash: [6, 4],
        value: fmt(3) }];
      const data = [d.t, control.setpoint];
      if (control.measured) {
        series.push({ label: `measured [${unit}]`, stroke: "#9467bd", width: 1.5, value: fmt(3) });
        data.push(control.measured);
      }
      state.plots.push(makePlot($("scope-c"), `${control.controller}: set-point`, series, data,
        `${control.dimension} [${unit}]`));
    }
    const commands = commandSeries(body, d.t);
    if (commands) {
      state.plots.push(makePlot($("scope-c"), "valve commands", commands.series, commands.data,
        "position", commands.names));
    }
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
    readable($("cutaway"));
    readable(state.diagram && state.diagram.svg);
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

  function teacherNorm() {
    const lo = parseFloat($("p-lo").value), hi = parseFloat($("p-hi").value);
    const ok = (v) => Number.isFinite(v) && v >= 0;
    const both = [ok(lo) ? lo : null, ok(hi) ? hi : null];
    if (both[0] === null && both[1] === null) return null;
    const base = state.scenarioNorm || state.norm;
    const out = [both[0] ?? base[0], both[1] ?? base[1]];
    return out[1] > out[0] ? out : null;
  }

  function rescale() {
    const mine = teacherNorm();
    for (const id of ["p-lo", "p-hi"]) $(id).classList.toggle("invalid", false);
    if (!mine && ($("p-lo").value.trim() || $("p-hi").value.trim())) {
      for (const id of ["p-lo", "p-hi"]) $(id).classList.toggle("invalid", true);
      setStatus("colour scale: two pressures in bar abs, the first below the second", true);
      return;
    }
    state.norm = mine || state.scenarioNorm || state.norm;
    if (state.run) { buildCutaway(state.run.data); drawAt(state.t); readable($("cutaway")); }
  }

  function init() {
    $("p-lo").addEventListener("change", rescale);
    $("p-hi").addEventListener("change", rescale);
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
    $("download-svg").addEventListener("click", () => download("/api/schematic", "circuit.svg"));
    window.addEventListener("resize", () => {
      const width = Math.max(300, $("stage").clientWidth - 30);
      for (const u of state.plots) u.setSize({ width, height: 200 });
      readable($("cutaway"));
      readable(state.diagram && state.diagram.svg);
    });
    loadScenarios().then(() => setStatus("ready: press Run"));
  }

  // for the end-to-end tests and the curious: the page's state, and a seek
  window.pneumoPage = { state, seek: (t) => { pause(); drawAt(t); }, play, pause };
  init();
})();
