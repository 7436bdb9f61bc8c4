// The designer's "measurement" system kind: a Klipper CSV dropped (or chosen) is identified by
// the server (/api/measurement); its PSD is drawn with the fitted modes and their intervals, the
// mode and the uncertainty box are filled from the identification, and after every analysis the
// PSD after each shaper is asked for (/api/measurement/shaped). Nothing is computed here.

import { COLORS, post } from "./app.js";

const $ = (id) => document.getElementById(id);
const state = { measured: null, inflight: null, shaped: 0, last: null };
const CONFIG = { responsive: true, displaylogo: false };
const escape = (text) => String(text).replace(/[&<>"]/g,
  (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
const fmt = (v, digits = 3) => (v === null || v === undefined ? "—"
  : Number(v).toPrecision(digits));

const STYLE = `
  #measurement-panel { display: none; margin: 4px 0 6px; }
  body.measurement #measurement-panel { display: block; }
  #measurement-drop { display: block; border: 2px dashed #9ab; border-radius: 6px;
    padding: 10px; text-align: center;
    color: #456; cursor: pointer; }
  #measurement-drop.over { background: #e8f1fb; border-color: #1f77b4; }
  #measurement-drop input { display: block; margin: 6px auto 0; max-width: 100%; }
  #measurement-info { font-size: 12px; margin-top: 4px; }
  #measurement-info.error { color: #b00020; font-weight: 600; }
  #measured-modes { font-size: 12px; padding: 2px 6px; }
  #measured-modes table { width: auto; }
`;

function panel() {
  const style = Object.assign(document.createElement("style"), { textContent: STYLE });
  document.head.append(style);
  const drop = Object.assign(document.createElement("label"), { id: "measurement-drop" });
  drop.append("drop a Klipper resonance CSV or raw accelerometer CSV here, or choose one:");
  const input = Object.assign(document.createElement("input"),
    { type: "file", id: "measurement-file", accept: ".csv,text/csv" });
  drop.append(input);
  const info = Object.assign(document.createElement("div"), { id: "measurement-info" });
  $("measurement-panel").append(drop, info);
  const log = Object.assign(document.createElement("input"), { type: "checkbox", id: "psd-log" });
  const logLabel = Object.assign(document.createElement("span"), { textContent: "log scale" });
  $("card-psd").querySelector("h2").append(log, logLabel);
  log.addEventListener("change", () => drawMeasured(state.last));
  input.addEventListener("change", () => input.files.length && upload(input.files[0]));
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    if (e.dataTransfer.files.length) upload(e.dataTransfer.files[0]);
  });
}

function say(text, error = false) {
  $("measurement-info").textContent = text;
  $("measurement-info").className = error ? "error" : "";
  document.body.dataset.measurement = error ? "error" : state.measured ? "loaded" : "";
}

async function upload(file) {
  say(`identifying ${file.name}…`);
  try {
    const response = await fetch(`/api/measurement?name=${encodeURIComponent(file.name)}`,
      { method: "POST", headers: { "Content-Type": "text/csv" }, body: file });
    const data = await response.json().catch(() => ({}));
    if (!response.ok) {
      throw new Error((data.detail || [{ message: response.statusText }])
        .map((d) => d.message).join("; "));
    }
    state.measured = data;
    state.last = null;
    fill(data);
    say(`${data.name}: ${data.modes.length} mode(s); intervals by ${data.uncertainty}`);
  } catch (err) {
    state.measured = null;
    say(err.message, true);
  }
  drawMeasured();
}

// the main mode's box: the one around it (a box spanning far-apart modes helps no design)
function mainBox(data) {
  const f = data.main.frequency;
  return data.boxes.find((b) => b.frequency[0] <= f && f <= b.frequency[1]) || data.box;
}

function set(id, value, notify = false) {
  $(id).value = +Number(value).toPrecision(4);
  if (notify) $(id).dispatchEvent(new Event("input"));
}

function fill(data) {
  const box = mainBox(data);
  const z = data.main.damping ?? (box.damping[0] + box.damping[1]) / 2;  // unresolved: the box
  $("frequency-slider").max = Math.max(200, Math.ceil(data.main.frequency));
  set("frequency", data.main.frequency, true);  // moves the box with it: set the box after
  set("damping", z, true);
  set("box-f-lo", box.frequency[0]);
  set("box-f-hi", box.frequency[1]);
  set("box-z-lo", box.damping[0]);
  set("box-z-hi", box.damping[1], true);
}

function modeShapes(data) {
  const shapes = [];
  for (const m of data.modes) {
    const [lo, hi] = m.frequency_interval;
    shapes.push({ type: "rect", xref: "x", yref: "paper", x0: lo, x1: hi, y0: 0, y1: 1,
                  fillcolor: "rgba(214,39,40,0.18)", line: { width: 0 }, layer: "below" });
    shapes.push({ type: "line", yref: "paper", y0: 0, y1: 1, x0: m.frequency, x1: m.frequency,
                  line: { color: "#d62728", width: 1 } });
  }
  return shapes;
}

function modeTable(data) {
  const rows = data.modes.map((m) => `<tr><td>${fmt(m.frequency, 4)}</td>
    <td>${fmt(m.frequency_interval[0], 4)} – ${fmt(m.frequency_interval[1], 4)}</td>
    <td>${fmt(m.damping)}</td><td>${fmt(m.damping_interval[0])} – ${fmt(m.damping_interval[1])}
    </td><td>${escape(m.quality)}</td></tr>`);
  const b = mainBox(data);
  $("measured-modes").innerHTML = `<table><thead><tr><th>mode [Hz]</th><th>95 % interval</th>
    <th>damping</th><th>95 % interval</th><th>quality</th></tr></thead>
    <tbody>${rows.join("")}</tbody></table>
    <div>uncertainty box of the main mode: ${fmt(b.frequency[0], 4)} – ${fmt(b.frequency[1], 4)}
    Hz, damping ${fmt(b.damping[0])} – ${fmt(b.damping[1])}
    ${data.note ? `; ${escape(data.note)}` : ""}
    </div>`;
}

function drawMeasured(shaped = null) {
  const card = $("card-psd");
  const data = state.measured;
  const shown = document.body.classList.contains("measurement") && data !== null;
  const resized = card.classList.contains("hidden") === shown;
  card.classList.toggle("hidden", !shown);
  if (!shown) return;
  if (resized) Plotly.purge("plot-psd");  // plotly sizes a plot when it is first drawn
  const s = data.spectrum;
  const traces = [
    { x: s.frequency, y: s.psd, mode: "lines", name: `measured (${data.name})`,
      line: { color: "#222", width: 2 } },
    { x: s.fit_frequency, y: s.fit, mode: "lines", name: "fitted modes",
      line: { color: "#d62728", dash: "dash", width: 1.5 } },
  ];
  for (const [i, r] of (shaped?.shapers || []).entries()) {
    const metrics = r.vibration === null ? "" : `: vibr. ${fmt(100 * r.vibration, 2)} %, `
      + `max_accel ${r.max_accel === null ? "—" : Math.round(r.max_accel)} mm/s²`;
    traces.push({ x: shaped.frequency, y: r.psd, mode: "lines", name: `${r.name}${metrics}`,
                  line: { color: COLORS[i % COLORS.length], width: 1.5 } });
  }
  Plotly.react("plot-psd", traces, {
    margin: { l: 70, r: 15, t: 10, b: 40 }, hovermode: "closest",
    legend: { x: 1, xanchor: "right", y: 1, bgcolor: "rgba(255,255,255,0.8)" },
    xaxis: { title: { text: "frequency [Hz]" } },
    yaxis: { title: { text: "PSD [(mm/s²)²/Hz]" },
             type: $("psd-log").checked ? "log" : "linear" },
    shapes: modeShapes(data) }, CONFIG);
  modeTable(data);
}

async function shape(body) {
  state.inflight?.abort();  // only the answer to the latest analysis is drawn
  state.inflight = new AbortController();
  const s = state.measured.spectrum;
  const request = { system: body.system, box: body.box, vtol: body.vtol, shapers: body.shapers,
                    spectrum: { frequency: s.frequency, psd: s.psd, normalized: s.normalized } };
  try {
    const shaped = await (await post("/api/measurement/shaped", request,
                                     state.inflight.signal)).json();
    state.last = shaped;
    drawMeasured(shaped);
    state.shaped += 1;
    document.body.dataset.shaped = String(state.shaped);
  } catch (err) {
    if (err.name !== "AbortError") say(err.message, true);
  }
}

function start() {
  panel();
  const kind = $("system-kind");
  kind.addEventListener("change", () => {
    document.body.classList.toggle("measurement", kind.value === "measurement");
    drawMeasured(state.last);
  });
  document.addEventListener("designer:analyzed", (e) => {
    if (state.measured && kind.value === "measurement") shape(e.detail.body);
  });
}

start();
