// The designer page: reads the controls, asks /api/analyze, draws the answer with plotly.
// Every number shown comes from the server (the inputshaping library); nothing is computed here.

const $ = (id) => document.getElementById(id);
export const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
const DEFAULT_SHAPERS = ["zv", "zvd", "ei"];
const state = { catalog: null, chosen: 0, seq: 0, last: null, updates: 0 };

// ---------- controls ----------

function linkSlider(id, onChange) {
  const box = $(id), slider = $(`${id}-slider`);
  slider.addEventListener("input", () => { box.value = slider.value; onChange(); });
  box.addEventListener("input", () => { slider.value = box.value; onChange(); });
}

// the catalog's key of a design ("design", as requests spell it; "kind" in older servers)

function kindOf(name) {
  return state.catalog.shapers.find((k) => (k.design ?? k.kind) === name);
}

function paramControl(p, value) {
  const label = document.createElement("label");
  label.textContent = p.label;
  if (p.type === "choice") {
    const select = document.createElement("select");
    for (const o of p.options) select.add(new Option(o, o));
    select.value = value;
    select.dataset.param = p.name;
    select.dataset.type = p.type;
    select.addEventListener("change", schedule);
    label.className = "pair";
    label.append(select, document.createElement("span"));
    return label;
  }
  const slider = Object.assign(document.createElement("input"),
    { type: "range", min: p.low, max: p.high, step: p.step, value });
  const box = Object.assign(document.createElement("input"),
    { type: "number", step: p.step, value });
  box.dataset.param = p.name;
  box.dataset.type = p.type;
  slider.addEventListener("input", () => { box.value = slider.value; schedule(); });
  box.addEventListener("input", () => { slider.value = box.value; schedule(); });
  label.append(slider, box);
  return label;
}

function addShaperRow(kindName) {
  const row = document.createElement("div");
  row.className = "shaper-row";
  const head = document.createElement("div");
  head.className = "head";
  const select = document.createElement("select");
  select.className = "kind";
  for (const k of state.catalog.shapers) select.add(new Option(k.label, k.design ?? k.kind));
  select.value = kindName;
  const remove = Object.assign(document.createElement("button"),
    { type: "button", textContent: "remove", className: "remove" });
  const params = document.createElement("div");
  params.className = "params";
  const fill = () => {
    params.replaceChildren(...kindOf(select.value).params.map((p) => paramControl(p, p.default)));
  };
  select.addEventListener("change", () => { fill(); schedule(); });
  remove.addEventListener("click", () => {
    if ($("shapers").children.length > 1) { row.remove(); state.chosen = 0; schedule(); }
  });
  head.append(select, remove);
  row.append(head, params);
  fill();
  $("shapers").append(row);
}

function readShapers() {
  return [...$("shapers").children].map((row) => {
    const params = {};
    for (const box of row.querySelectorAll(".params [data-param]")) {
      params[box.dataset.param] = box.dataset.type === "choice" || box.value === "" ? box.value
        : Number(box.value);
    }
    return { design: row.querySelector("select.kind").value, params };
  });
}

function number(id) {
  const text = $(id).value;
  return text === "" ? text : Number(text);  // "" reaches the server, which names the field
}

const isCrane = () => $("system-kind").value === "crane";

function request() {
  const shapers = readShapers();
  const crane = isCrane();
  return {
    system: crane ? { kind: "crane", rope_length: number("rope") }
      : { kind: "mode", frequency: number("frequency"), damping: number("damping") },
    box: crane ? { rope_length: [number("box-l-lo"), number("box-l-hi")] }
      : { frequency: [number("box-f-lo"), number("box-f-hi")],
          damping: [number("box-z-lo"), number("box-z-hi")] },
    vtol: number("vtol") / 100,
    definition: $("definition").value,
    shapers,
    selected: Math.min(state.chosen, shapers.length - 1),
    ...(crane ? { move: { distance: number("distance"), max_velocity: number("max-velocity"),
                          max_acceleration: number("max-acceleration") } } : {}),
  };
}

// a box keeps its width relative to its nominal value when that value moves
function follow(id, range) {
  let last = Number($(id).value);
  return () => {
    const now = Number($(id).value);
    if (now > 0 && last > 0) {
      for (const r of range) $(r).value = +(Number($(r).value) * now / last).toPrecision(4);
      last = now;
    }
    schedule();
  };
}

// ---------- talking to the server ----------

let timer = null;
function schedule() {
  document.body.dataset.pending = "1";  // cleared once the answer to the latest input is drawn
  clearTimeout(timer);
  timer = setTimeout(update, 120);
}

function showStatus(text, error = false) {
  $("status").textContent = text;
  $("status").className = error ? "error" : "";
  document.body.dataset.error = error ? text : "";
}

export async function post(url, body, signal = undefined) {
  const response = await fetch(url, {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    signal,
  });
  if (!response.ok) {
    const data = await response.json().catch(() => ({}));
    const detail = (data.detail || [{ field: "", message: response.statusText }])
      .map((d) => (d.field ? `${d.field}: ${d.message}` : d.message)).join("; ");
    throw new Error(detail);
  }
  return response;
}

async function update() {
  const seq = ++state.seq;
  const started = performance.now();
  state.inflight?.abort();  // only the answer to the latest input is drawn
  state.inflight = new AbortController();
  showStatus("computing…");
  try {
    const body = request();
    const data = await (await post("/api/analyze", body, state.inflight.signal)).json();
    if (seq !== state.seq) return;  // a newer request is on its way
    state.last = data;
    render(data);
    // other views of the same answer (measurement.js) draw on this
    document.dispatchEvent(new CustomEvent("designer:analyzed", { detail: { data, body } }));
    state.updates += 1;
    document.body.dataset.updates = String(state.updates);
    showStatus(`updated in ${((performance.now() - started) / 1000).toFixed(2)} s`);
  } catch (err) {
    if (seq === state.seq && err.name !== "AbortError") showStatus(err.message, true);
  }
  if (seq === state.seq) document.body.dataset.pending = "";
}

async function download(format) {
  const req = request();
  const body = { system: req.system, box: req.box, vtol: req.vtol,
                 shaper: req.shapers[req.selected], format,
                 ...(format === "c-header" ? { fs: number("export-fs") } : {}) };
  try {
    const response = await post("/api/export", body);
    const name = /filename="([^"]+)"/.exec(response.headers.get("Content-Disposition"))[1];
    const url = URL.createObjectURL(await response.blob());
    const a = Object.assign(document.createElement("a"), { href: url, download: name });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  } catch (err) {
    showStatus(err.message, true);
  }
}

// ---------- drawing ----------

// The legend sits above the plot, each entry as wide as its own text (fixed thirds let a long
// name such as "Cheby2-BS4" run into the next entry). plotly's toolbar is not shown: it would
// cover legends, colorbars and the heat map's corner (dragging still zooms, a double click
// resets the view, and the page has its own downloads).
const LAYOUT = { margin: { l: 55, r: 15, t: 10, b: 40 },
                 legend: { orientation: "h", x: 0, xanchor: "left", y: 1.02, yanchor: "bottom",
                           font: { size: 9 } },
                 hovermode: "closest" };
const CONFIG = { responsive: true, displaylogo: false, displayModeBar: false };
const COLORBAR = { title: { text: "V [%]" }, thickness: 12 };
const pct = (a) => a.map((v) => (v === null ? null : 100 * v));

// Impulses of different shapers at (nearly) the same time would hide each other's stems: each
// such impulse is drawn shifted by its shaper's slot, a small fixed step; hover gives the time.
function dodged(data) {
  const sets = data.shapers.map((s) => (s.impulses ? s.impulses.times : []));
  const span = Math.max(1e-9, ...sets.flat());
  const near = 0.01 * span, step = 0.012 * span;
  const slots = sets.map((_, i) => i).filter((i) => sets[i].length);
  return sets.map((times, i) => times.map((t) => {
    const sharing = slots.filter((j) => sets[j].some((u) => Math.abs(u - t) <= near));
    return sharing.length > 1 ? t + step * (sharing.indexOf(i) - (sharing.length - 1) / 2) : t;
  }));
}

function drawShapes(data) {
  const impulses = [], frf = [];
  const shifted = dodged(data);
  data.shapers.forEach((s, i) => {
    const color = COLORS[i % COLORS.length];
    if (s.impulses) {
      const x = [], y = [];
      shifted[i].forEach((t, k) => {  // a stem per impulse
        x.push(t, t, null);
        y.push(0, s.impulses.amplitudes[k], null);
      });
      impulses.push({ x, y, mode: "lines", name: s.shaper.name, line: { color, width: 2 },
                      legendgroup: i, hoverinfo: "skip" });
      impulses.push({ x: shifted[i], y: s.impulses.amplitudes, mode: "markers",
                      marker: { color }, showlegend: false, legendgroup: i,
                      name: s.shaper.name, customdata: s.impulses.times,
                      hovertemplate: "t = %{customdata:.4f} s<br>A = %{y:.4f}" });
    } else if (s.kernel) {  // a smoother: its kernel w(t) on the right axis, in place of stems
      impulses.push({ x: s.kernel.times, y: s.kernel.values, mode: "lines", yaxis: "y2",
                      name: `${s.shaper.name} kernel`, line: { color, width: 2 },
                      fill: "tozeroy", legendgroup: i,
                      hovertemplate: "t = %{x:.4f} s<br>w = %{y:.4g} 1/s" });
    } else {
      frf.push({ x: s.frequency_response.frequency, y: s.frequency_response.magnitude,
                 mode: "lines", name: s.shaper.name, line: { color } });
    }
  });
  const kernels = data.shapers.some((s) => s.kernel);
  const y2 = { title: { text: "kernel w(t) [1/s]" }, overlaying: "y", side: "right",
               rangemode: "tozero", showgrid: false };
  Plotly.react("plot-shape", impulses, { ...LAYOUT, xaxis: { title: { text: "time [s]" } },
                                          yaxis: { title: { text: "impulse amplitude [-]" } },
                                          ...(kernels ? { yaxis2: y2 } : {}),
                                          margin: { ...LAYOUT.margin, r: kernels ? 55 : 15 } },
               CONFIG);
  $("card-frf").classList.toggle("hidden", frf.length === 0);
  if (frf.length) {
    Plotly.react("plot-frf", frf, { ...LAYOUT, xaxis: { title: { text: "frequency [Hz]" } },
                                    yaxis: { title: { text: "|H| [-]" }, type: "log" } }, CONFIG);
  }
}

function drawCurves(data) {
  const { frequency: fn } = data.nominal;
  const [flo, fhi] = data.box.frequency;
  const tol = 100 * data.vtol;
  const traces = (key, x) => data.shapers.map((s, i) => ({
    x, y: pct(s[key]), mode: "lines", name: s.shaper.name,
    line: { color: COLORS[i % COLORS.length] } }));
  const yaxis = { title: { text: "residual vibration V [%]" }, range: [0, 100] };
  Plotly.react("plot-frequency", [...traces("frequency_curve", data.frequency),
    ...references(data.frequency, tol, [flo, fhi], fn)], {
    ...LAYOUT, xaxis: { title: { text: "frequency [Hz]" } }, yaxis }, CONFIG);
  Plotly.react("plot-diagonal", [...traces("diagonal_curve", data.scale),
    ...references(data.scale, tol, [flo / fn, fhi / fn], 1)], {
    ...LAYOUT, xaxis: { title: { text: "scale s [-]" } }, yaxis }, CONFIG);
}

// the tolerance, the box and the nominal mode as traces (plotly's shapes have no legend
// entry), marked meta "reference" so the shapers' curves can be told from them
function references(x, tol, [lo, hi], nominal) {
  const ref = { mode: "lines", hoverinfo: "skip", meta: "reference" };
  return [
    { ...ref, x: [x[0], x[x.length - 1]], y: [tol, tol], name: `V_tol ${tol.toFixed(1)} %`,
      line: { color: "#555", dash: "dash", width: 1 } },
    { ...ref, x: [lo, hi, hi, lo, lo], y: [0, 0, 100, 100, 0], name: "box", fill: "toself",
      fillcolor: "rgba(255,190,0,0.15)", line: { width: 0 } },
    { ...ref, x: [nominal, nominal], y: [0, 100], name: "nominal",
      line: { color: "#999", dash: "dot", width: 1 } },
  ];
}

function drawSurface(data) {
  const s = data.surface;
  const z = s.vibration.map(pct);
  $("surface-name").textContent = s.name;
  const [flo, fhi] = data.box.frequency, [zlo, zhi] = data.box.damping;
  if ($("surface-kind").value === "surface") {
    const tol = 100 * data.vtol;  // the box outlined at the height of the tolerance
    Plotly.react("plot-surface", [{ type: "surface", x: s.frequency, y: s.damping, z,
      cmin: 0, cmax: 100, colorscale: "Viridis", colorbar: COLORBAR },
    { type: "scatter3d", mode: "lines", name: "box at V_tol", hoverinfo: "skip",
      x: [flo, fhi, fhi, flo, flo], y: [zlo, zlo, zhi, zhi, zlo], z: Array(5).fill(tol),
      line: { color: "#ff0", width: 5 } }], {
      margin: { l: 0, r: 0, t: 0, b: 0 },
      legend: { x: 0, y: 1, xanchor: "left", yanchor: "top" },
      scene: { xaxis: { title: { text: "frequency [Hz]" } },
               yaxis: { title: { text: "damping ratio [-]" } },
               zaxis: { title: { text: "V [%]" }, range: [0, 100] } } }, CONFIG);
    return;
  }
  const tol = 100 * data.vtol;
  Plotly.react("plot-surface", [
    { type: "heatmap", x: s.frequency, y: s.damping, z, zmin: 0, zmax: 100,
      colorscale: "Viridis", colorbar: COLORBAR, showlegend: false, name: s.name },
    { type: "contour", x: s.frequency, y: s.damping, z, showscale: false, hoverinfo: "skip",
      contours: { coloring: "lines", start: tol, end: tol, size: 1 }, showlegend: true,
      line: { color: "#ff4d4d", width: 1.5 }, name: "V = V_tol", meta: "reference" },
    { type: "scatter", mode: "lines", x: [flo, fhi, fhi, flo, flo], y: [zlo, zlo, zhi, zhi, zlo],
      line: { color: "#ff0", width: 2 }, name: "box", hoverinfo: "skip", meta: "reference" },
  ], { ...LAYOUT,
       xaxis: { title: { text: "frequency [Hz]" } },
       yaxis: { title: { text: "damping ratio [-]" } } }, CONFIG);
}

function drawResponse(data) {
  const crane = data.response.kind === "crane";
  const scale = crane ? 180 / Math.PI : 1;
  $("response-title").textContent = crane ? "Crane move: payload swing (nonlinear model)"
    : "Step response of the nominal mode";
  const traces = data.response.traces.map((r, i) => ({
    x: r.time, y: r.output.map((v) => (v === null ? null : scale * v)), mode: "lines",
    name: r.name, line: { color: i === 0 ? "#999" : COLORS[(i - 1) % COLORS.length] } }));
  Plotly.react("plot-response", traces, { ...LAYOUT, xaxis: { title: { text: "time [s]" } },
    yaxis: { title: { text: crane ? "swing θx [deg]" : "response to a unit step [-]" } } }, CONFIG);
}

// one number format in the table: fixed point, a number of decimals set by the unit
// (seconds 3, percent 1, degrees 2, millimetres 2), so a column's digits line up
const DECIMALS = { s: 3, pct: 1, deg: 2, mm: 2 };
const fixed = (unit) => (v) => (v === null || v === undefined || !Number.isFinite(Number(v))
  ? "—" : Number(v).toFixed(DECIMALS[unit]));
const sec = fixed("s"), pctf = fixed("pct"), degf = fixed("deg"), mm = fixed("mm");
const times100 = (v) => (v === null || v === undefined ? v : 100 * v);

// not settled within the simulated window: say how long was looked at
const settled = (t, window) => (t === null ? `> ${sec(window)}` : sec(t));
const deg = (v) => (v === null ? null : v * 180 / Math.PI);
const COLUMNS = [
  ["shaper", (m) => m.name],
  ["impulses", (m) => m.n_impulses ?? (m.kernel_degree === null ? "IIR"
    : `kernel (degree ${m.kernel_degree})`)],
  ["duration [s]", (m) => sec(m.duration)],
  ["V nominal [%]", (m) => pctf(times100(m.residual_nominal))],
  ["band along f [% f<sub>n</sub>]", (m) => pctf(times100(m.band_frequency.relative_width))],
  ["band diagonal [% f<sub>n</sub>]", (m) => pctf(times100(m.band_diagonal.relative_width))],
  ["robust area of box [%]", (m) => pctf(times100(m.robust_area_box))],
  ["worst V in box [%]", (m) => pctf(times100(m.worst_in_box))],
  ["shaped step settles 1 % [s]", (m) => sec(m.shaped_step.settling_1pct)],
  ["shaped step overshoot [%]", (m) => pctf(times100(m.shaped_step.overshoot))],
];
const RESPONSE_COLUMNS = {
  step: [["response settles 1 % [s]", (r, w) => settled(r.settling_time, w)],
         ["response overshoot [%]", (r) => pctf(times100(r.overshoot))]],
  crane: [["payload settles [s]", (r, w) => settled(r.settling_time, w)],
          ["max swing [deg]", (r) => degf(deg(r.max_swing))],
          ["residual swing [deg]", (r) => degf(deg(r.residual_swing))],
          ["distance error [mm]", (r) => mm(r.distance_error === null ? null
            : 1000 * r.distance_error)]],
};

function drawTable(data) {
  const extra = RESPONSE_COLUMNS[data.response.kind];
  $("metrics").tHead.rows[0].innerHTML = ["chosen", ...COLUMNS.map((c) => c[0]),
    ...extra.map((c) => c[0])].map((h) => `<th>${h}</th>`).join("");
  const rows = data.shapers.map((s, i) => {
    const m = s.metrics;
    const cells = [...COLUMNS.map((c) => c[1](m)), ...extra.map((c) => c[1](m.response, data.response.window))];
    const tr = document.createElement("tr");
    const radio = Object.assign(document.createElement("input"),
      { type: "radio", name: "chosen", checked: i === data.surface.shaper });
    radio.addEventListener("change", () => { state.chosen = i; schedule(); });
    const first = document.createElement("td");
    first.append(radio);
    tr.append(first, ...cells.map((c) => Object.assign(document.createElement("td"),
      { textContent: c })));
    return tr;
  });
  $("metrics").tBodies[0].replaceChildren(...rows);
  const notes = data.shapers.filter((s) => s.metrics.note).map((s) => Object.assign(
    document.createElement("li"), { textContent: `${s.metrics.name}: ${s.metrics.note}` }));
  $("notes").replaceChildren(...notes);
}

function render(data) {
  // without an IIR frequency response the step response takes the whole row
  const wide = data.shapers.every((s) => !s.frequency_response);
  const resized = $("card-response").classList.contains("wide") !== wide;
  $("card-response").classList.toggle("wide", wide);
  if (resized) Plotly.purge("plot-response");  // plotly sizes a plot when it is first drawn
  drawShapes(data);
  drawCurves(data);
  drawSurface(data);
  drawResponse(data);
  drawTable(data);
}

// ---------- start ----------

async function start() {
  state.catalog = await (await fetch("/api/catalog")).json();
  linkSlider("frequency", follow("frequency", ["box-f-lo", "box-f-hi"]));
  linkSlider("rope", follow("rope", ["box-l-lo", "box-l-hi"]));
  $("system-kind").addEventListener("change", () => {
    document.body.classList.toggle("crane", isCrane());
    schedule();
  });
  linkSlider("damping", schedule);
  linkSlider("vtol", schedule);
  for (const id of ["box-f-lo", "box-f-hi", "box-z-lo", "box-z-hi", "box-l-lo", "box-l-hi",
                    "distance", "max-velocity", "max-acceleration"]) {
    $(id).addEventListener("input", schedule);
  }
  $("definition").addEventListener("change", schedule);
  $("surface-kind").addEventListener("change", () => state.last && drawSurface(state.last));
  $("add-shaper").addEventListener("click", () => {
    if ($("shapers").children.length < state.catalog.limits.shapers[1]) {
      addShaperRow("zv");
      schedule();
    }
  });
  $("download-json").addEventListener("click", () => download("json"));
  $("download-c").addEventListener("click", () => download("c-header"));
  $("download-rrf").addEventListener("click", () => download("rrf"));
  $("download-klipper").addEventListener("click", () => download("klipper"));
  for (const name of DEFAULT_SHAPERS) addShaperRow(name);
  await update();
}

start();
