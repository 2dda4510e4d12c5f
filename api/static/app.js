// swarmevo dashboard: runs (submit, list, live curves over SSE), champions, replays. No build step.
"use strict";
const API = "/api/v1";
const COLOURS = ["rgb(40,90,220)", "rgb(220,40,40)", "rgb(30,160,60)", "rgb(120,120,120)"];
const STAGE_COLOURS = { exploration: COLOURS[0], decomposition: COLOURS[1], transportation: COLOURS[2],
                        allocation: "#7a3fb0", "single-a": "#333", "single-b": "#333" };
let cleanup = [];

const $ = (sel, root = document) => root.querySelector(sel);
const fmt = (x, d = 3) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));
// Every element with text from the api is built here: strings become text nodes, never HTML.
function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") el.className = v;
    else if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(el.dataset, v);
    else el.setAttribute(k, v === true ? "" : String(v));
  }
  el.append(...children.flat().filter((c) => c !== null && c !== undefined && c !== false)
    .map((c) => (c instanceof Node ? c : document.createTextNode(String(c)))));
  return el;
}
const statusClass = (st) => `status status-${String(st).replace(/[^A-Z]/g, "")}`;

function token() { return localStorage.getItem("swarmevo-token") || ""; }
async function api(path, options = {}) {
  const headers = Object.assign({ "Content-Type": "application/json" }, options.headers || {});
  if (token()) headers.Authorization = `Bearer ${token()}`;
  const r = await pollWhilePending(await fetch(API + path, Object.assign({}, options, { headers })), headers);
  const body = r.headers.get("content-type")?.includes("json") ? await r.json() : await r.text();
  if (!r.ok) {
    const d = body && body.detail;
    throw new Error(Array.isArray(d) ? d.map((e) => `${(e.loc || []).slice(1).join(".")}: ${e.msg}`).join("; ") : (d || r.status));
  }
  return body;
}
// A replay or video that takes longer than the server waits answers 202 with the URL of its result.
async function pollWhilePending(r, headers) {
  while (r.status === 202) {
    const url = r.headers.get("Location");
    await new Promise((done) => setTimeout(done, 1000));
    r = await fetch(url, { headers: { Authorization: headers.Authorization || "" } });
  }
  return r;
}
function mount(id) {
  cleanup.forEach((f) => f()); cleanup = [];
  const view = $("#view");
  view.replaceChildren($(id).content.cloneNode(true));
  return view;
}
function every(ms, f) { f(); const h = setInterval(f, ms); cleanup.push(() => clearInterval(h)); }
function eta(s) { if (s === null || s === undefined) return "–"; if (s < 90) return `${Math.round(s)} s`; return `${Math.round(s / 60)} min`; }

// --- runs ------------------------------------------------------------------------------------------
function showRuns() {
  const view = mount("#tpl-runs");
  $("#start-curl", view).textContent = $("#start-curl", view).textContent.replace("http://127.0.0.1:8000", location.origin);
  $("#submit-form", view).addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    const body = { experiment: f.get("experiment"), fitness: f.get("fitness"), preset: f.get("preset"), seed: Number(f.get("seed")) };
    if (f.get("name")) body.name = f.get("name");
    const overrides = {};
    for (const key of ["generations", "mu", "lam", "episodes", "heldout", "steps_subtask", "steps_full", "collision_weight",
                       "sigma0", "f2_bootstrap"]) {
      if (f.get(key)) overrides[key] = Number(f.get(key));
    }
    if (f.get("strategy")) overrides.strategy = f.get("strategy");
    if (Object.keys(overrides).length) body.overrides = overrides;
    $("#submit-error").textContent = "";
    try { const run = await api("/runs", { method: "POST", body: JSON.stringify(body) }); location.hash = `#/runs/${run.id}`; }
    catch (e) { $("#submit-error").textContent = e.message; }
  });
  every(2000, async () => {
    const page = await api("/runs?limit=100");
    const demo = page.data.find((r) => r.name === "demo");  // the newest demo run (runs come newest first)
    const link = $("#start-demo");
    if (link) link.closest("li").hidden = !demo;  // without --demo there is no demo run to point to
    if (link && demo) link.href = `#/runs/${demo.id}`;
    const chosen = new Set([...document.querySelectorAll("#runs-table input.pick:checked")].map((c) => c.value));
    const rows = page.data.map((r) => h("tr", { class: "clickable", dataset: { id: r.id },
      onclick: (ev) => { if (!ev.target.classList.contains("pick")) location.hash = `#/runs/${encodeURIComponent(r.id)}`; } },
      h("td", {}, h("input", { type: "checkbox", class: "pick", value: r.id, checked: chosen.has(r.id), onchange: pickedChanged })),
      h("td", {}, r.name), h("td", {}, r.experiment), h("td", {}, r.fitness), h("td", {}, r.preset),
      h("td", { class: statusClass(r.status) }, r.status), h("td", {}, r.stage || "–"),
      h("td", {}, `${r.generation}/${r.generations_total}`), h("td", {}, fmt(r.best_fitness)), h("td", {}, eta(r.eta_seconds))));
    const body = $("#runs-table tbody");
    if (!body) return;
    body.replaceChildren(...rows);
    pickedChanged();
  });
  $("#compare-runs", view).addEventListener("click", () => {
    const ids = [...document.querySelectorAll("#runs-table input.pick:checked")].map((c) => c.value);
    location.hash = `#/compare/${ids.join(",")}`;
  });
}
function pickedChanged() {
  const n = document.querySelectorAll("#runs-table input.pick:checked").length;
  const b = $("#compare-runs");
  if (b) b.disabled = n < 2;
}

// Fitness curves with uPlot (vendored from npm, api/static/vendor/): axes with ticks, a legend, hover values.
const RUN_COLOURS = ["#285adc", "#dc2828", "#1ea03c", "#7a3fb0", "#e08a00", "#00838f", "#555"];
function chartFor(container, stage) {
  let fig = [...container.querySelectorAll("figure")].find((f) => f.dataset.stage === stage);
  if (!fig) {
    fig = h("figure", {}, h("figcaption", {}, stage), h("div", { class: "plot" }));
    fig.dataset.stage = stage;
    container.appendChild(fig);
  }
  return fig;
}
// ``lines``: [{label, colour, dash, points: [[generation, value], …]}]; one x axis over every generation.
function plotLines(fig, lines) {
  const xs = [...new Set(lines.flatMap((l) => l.points.map((p) => p[0])))].sort((a, b) => a - b);
  const data = [xs, ...lines.map((l) => { const m = new Map(l.points); return xs.map((x) => (m.has(x) ? m.get(x) : null)); })];
  const key = lines.map((l) => l.label).join("|");
  if (fig._plot && fig._plotKey === key) { fig._plot.setData(data); return; }
  if (fig._plot) fig._plot.destroy();
  const opts = {
    width: 420, height: 240, scales: { x: { time: false } },
    series: [{ label: "generation" }, ...lines.map((l) => ({ label: l.label, stroke: l.colour, dash: l.dash, width: 1.5,
                                                           spanGaps: true, value: (u, v) => fmt(v, 2) }))],
    axes: [{ label: "generation", incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000] }, { label: "fitness", size: 60 }],
  };
  fig._plot = new uPlot(opts, data, fig.querySelector(".plot"));
  fig._plotKey = key;
}
function curves(rows, name, colour) {
  const label = (what) => (name ? `${name} ${what}` : what);
  return [{ label: label("best"), colour, dash: [], points: rows.filter((r) => r.best !== null).map((r) => [r.index, r.best]) },
          { label: label("mean"), colour, dash: [5, 4], points: rows.filter((r) => r.mean !== null).map((r) => [r.index, r.mean]) }];
}

function showRun(id) {
  const view = mount("#tpl-run");
  const byStage = {};
  let total = {};
  const update = (r) => {
    const changed = Object.entries(r.overrides || {}).map(([k, v]) => `${k} ${v}`).join(", ");
    $("#run-title").textContent = `${r.name} — ${r.experiment} ${r.fitness} (${r.preset}${changed ? `: ${changed}` : ""}, seed ${r.seed})`;
    $("#run-summary").replaceChildren(h("span", { class: statusClass(r.status) }, r.status), ` ${r.reason || ""}`,
      ` · stage ${r.stage || "–"} · best ${fmt(r.best_fitness)} · mean ${fmt(r.mean_fitness)} · ${fmt(r.evals_per_second, 1)} eval/s`);
    const frac = r.world_steps_total ? r.world_steps_done / r.world_steps_total : 0;
    $("#run-progress-bar").style.width = `${(100 * frac).toFixed(1)}%`;
    $("#run-progress-text").textContent = `generation ${r.generation} of ${r.generations_total} · ${(100 * frac).toFixed(0)}% of the world steps · ETA ${eta(r.eta_seconds)}`;
    $("#run-cancel").disabled = ["SUCCEEDED", "FAILED", "CANCELLED"].includes(r.status);
    runNote(r);
  };
  $("#run-cancel").addEventListener("click", async () => { try { update(await api(`/runs/${encodeURIComponent(id)}/cancel`, { method: "POST" })); } catch (e) { alert(e.message); } });
  const stages = async () => {
    const spec = await api(`/runs/${encodeURIComponent(id)}`);
    update(spec);
    total = spec.generations_total;
    showDocument(spec);
  };
  stages();
  const source = new EventSource(`${API}/runs/${encodeURIComponent(id)}/events`);
  source.addEventListener("generation", (ev) => {
    const g = JSON.parse(ev.data);
    (byStage[g.stage] = byStage[g.stage] || []).push(g);
    plotLines(chartFor($("#charts"), g.stage), curves(byStage[g.stage], "", STAGE_COLOURS[g.stage] || "#333"));
  });
  source.addEventListener("status", (ev) => update(JSON.parse(ev.data)));
  source.addEventListener("end", () => { source.close(); loadRunChampions(id); });
  cleanup.push(() => source.close());
  every(3000, async () => { try { update(await api(`/runs/${encodeURIComponent(id)}`)); } catch (e) { /* shown by the next tick */ } });
  loadRunChampions(id);
  return view;
}
// A run submitted as an experiment document shows it, and a run names the stages it took from the cache.
function showDocument(r) {
  const cached = Object.entries(r.cached_stages || {});
  const note = $("#run-cached");
  note.hidden = cached.length === 0;
  note.textContent = cached.length ? `from the stage cache: ${cached.map(([s, src]) => `${s} (run ${src.slice(0, 8)})`).join(", ")}` : "";
  const box = $("#run-document");
  box.hidden = !r.document;
  if (!r.document) return;
  box.querySelector("summary").textContent = `experiment document ${r.document.name || ""} · sha256 ${(r.document_sha256 || "").slice(0, 12)}`;
  box.querySelector("pre").textContent = JSON.stringify(r.document, null, 2);
}
// A demo run says what it is, and what a real run would take here, from this run's own pace.
let presetCosts = null;
async function runNote(r) {
  const note = $("#run-note");
  if (!note || r.name !== "demo") return;
  presetCosts = presetCosts || await api("/presets");
  const small = presetCosts.find((p) => p.preset === "small");
  const hours = (steps) => (r.world_steps_per_second ? `about ${(steps / r.world_steps_per_second / 3600).toFixed(1)} h` : "(known once this run has started)");
  note.replaceChildren("A smoke-sized demo run: it shows the machinery (a coordinator, Ray workers, SQLite, live curves) in a "
    + "few minutes, and at this budget its champions collect next to nothing. What evolution reaches at the small preset: ",
    h("a", { href: "#/champions" }, "the reference champions"), " and ",
    h("a", { href: "/results/small/runs-f2/README.md" }, "the report"),
    `. At this run's pace (${r.world_steps_per_second ? Math.round(r.world_steps_per_second).toLocaleString("en") : "–"} world steps per second), `
    + `one composite trial of the small preset (${Number(small.world_steps.composite).toLocaleString("en")} world steps) takes `
    + `${hours(small.world_steps.composite)} on this machine, a single-network trial ${hours(small.world_steps["single-a"])}.`);
  note.hidden = false;
}
async function loadRunChampions(runId) {
  const page = await api(`/champions?limit=500`);
  const mine = page.data.filter((c) => c.run_id === runId);
  const el = $("#run-champions");
  if (el) el.replaceChildren(mine.length ? championTable(mine) : h("p", {}, "none yet"));
}

// --- runs side by side -----------------------------------------------------------------------------
async function showCompare(ids) {
  const view = mount("#tpl-compare");
  const runs = await Promise.all(ids.map((id) => api(`/runs/${encodeURIComponent(id)}`)));
  const gens = await Promise.all(ids.map((id) => api(`/runs/${encodeURIComponent(id)}/generations?limit=5000`)));
  $("#compare-title", view).textContent = `Runs side by side: ${runs.map((r) => r.name).join(", ")}`;
  const stages = [...new Set(gens.flatMap((g) => g.data.map((row) => row.stage)))];
  for (const stage of stages) {
    const lines = runs.flatMap((r, k) => curves(gens[k].data.filter((row) => row.stage === stage), r.name,
                                                RUN_COLOURS[k % RUN_COLOURS.length]));
    plotLines(chartFor($("#compare-charts", view), stage), lines);
  }
  const page = await api("/champions?limit=500");
  const mine = page.data.filter((c) => ids.includes(c.run_id));
  const names = Object.fromEntries(runs.map((r) => [r.id, r.name]));
  $("#compare-champions", view).replaceChildren(mine.length ? championTable(mine, names) : h("p", {}, "none yet"));
}

// --- champions -------------------------------------------------------------------------------------
function championTable(rows, runNames) {
  const heads = [...(runNames ? ["run"] : []), "id", "experiment", "fitness", "task", "held-out fitness", "collected",
                 "unpacked", "coverage", "source", "", "", ""];
  return h("table", {}, h("thead", {}, h("tr", {}, heads.map((t) => h("th", {}, t)))),
           h("tbody", {}, rows.map((c) => championRow(c, runNames))));
}
function championRow(c, runNames) {
  const held = c.heldout || {};
  return h("tr", {}, runNames ? h("td", {}, runNames[c.run_id] || c.run_id) : null,
    h("td", {}, c.id), h("td", {}, c.experiment), h("td", {}, c.fitness), h("td", {}, c.task), h("td", {}, fmt(c.heldout_fitness)),
    h("td", {}, fmt(held.resources_collected, 2)), h("td", {}, fmt(held.packages_unpacked, 2)), h("td", {}, fmt(held.coverage, 1)),
    h("td", {}, source(c)),
    h("td", {}, h("a", { href: `${API}/champions/${encodeURIComponent(c.id)}/artefact`, download: true }, "download")),
    h("td", {}, h("a", { href: `#/replay/${encodeURIComponent(c.id)}`, class: "replay-link" }, "replay")),
    h("td", {}, h("a", { href: `#/analyses/new/${encodeURIComponent(c.id)}`, class: "analyse-link" }, "analyse")));
}
function source(c) {
  const r = c.reference;
  if (!r) return "evolved here";
  const trial = r.trial !== undefined && r.trials ? `, best of ${r.trials} trials` : "";
  const set = Object.entries(r.overrides || {}).map(([k, v]) => `${k}=${v}`).join(", ");
  const overrides = set ? ` with ${set}` : "";
  const report = typeof r.report === "string" && r.report
    ? [" (", h("a", { href: `/results/${r.report.replace(/^docs\/results\//, "").split("/").map(encodeURIComponent).join("/")}` }, "report"), ")"]
    : [];
  return h("span", {}, h("span", { class: "reference" }, `reference: ${r.preset || "?"} preset${overrides}${trial}`), ...report);
}
function showChampions() {
  const view = mount("#tpl-champions");
  const load = async () => {
    const f = new FormData($("#champion-filter"));
    const q = new URLSearchParams([...f.entries()].filter(([, v]) => v));
    const page = await api(`/champions?limit=200&${q}`);
    const table = $("#champions-table");
    if (table) table.replaceChildren(championTable(page.data));  // else the page was left meanwhile
  };
  $("#champion-filter", view).addEventListener("change", load);
  load();
}

// --- replays ---------------------------------------------------------------------------------------
function drawFrame(canvas, traj, frame) {
  const ctx = canvas.getContext("2d");
  const [W, H] = traj.arena, s = Math.min(canvas.width / W, canvas.height / H);
  const X = (x) => x * s, Y = (y) => canvas.height - y * s;
  ctx.fillStyle = "#fafaf7"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#ebe4d2"; ctx.fillRect(0, 0, X(traj.nest_width), canvas.height);
  const d = traj.decomposition;
  ctx.fillStyle = "#ffe2c8"; ctx.beginPath(); ctx.arc(X(d.center[0]), Y(d.center[1]), d.radius * s, 0, 2 * Math.PI); ctx.fill();
  ctx.fillStyle = "#333";
  for (const y of traj.bollards.y) { ctx.beginPath(); ctx.arc(X(traj.bollards.x), Y(y), Math.max(1, traj.bollards.radius * s), 0, 2 * Math.PI); ctx.fill(); }
  const half = traj.package_side / 2;
  ctx.fillStyle = "rgb(120,80,40)";
  for (const [x, y, a] of frame.packages) {
    ctx.save(); ctx.translate(X(x), Y(y)); ctx.rotate(-a); ctx.fillRect(-half * s, -half * s, 2 * half * s, 2 * half * s); ctx.restore();
  }
  ctx.fillStyle = "rgb(230,170,20)";
  for (const [x, y] of frame.resources) { ctx.beginPath(); ctx.arc(X(x), Y(y), Math.max(2, traj.resource_radius * s), 0, 2 * Math.PI); ctx.fill(); }
  frame.robots.forEach(([x, y, a], i) => {
    const r = Math.max(3, traj.robot_radius * s);
    ctx.fillStyle = COLOURS[frame.subtask[i]] || "#000";
    ctx.beginPath(); ctx.arc(X(x), Y(y), r, 0, 2 * Math.PI); ctx.fill();
    ctx.strokeStyle = "#222"; ctx.beginPath(); ctx.moveTo(X(x), Y(y)); ctx.lineTo(X(x) + 1.6 * r * Math.cos(a), Y(y) - 1.6 * r * Math.sin(a)); ctx.stroke();
  });
  ctx.strokeStyle = "#222"; ctx.strokeRect(0, 0, X(W), canvas.height);
}
function showReplay(id) {
  const view = mount("#tpl-replay");
  api(`/champions/${encodeURIComponent(id)}`).then((c) => { $("#replay-title").textContent = `Replay of champion ${c.id}: ${c.experiment} ${c.fitness} ${c.task}`; });
  let timer = null;
  cleanup.push(() => clearInterval(timer));
  $("#replay-form", view).addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    const body = { seed: Number(f.get("seed")), every: 10 };
    if (f.get("steps")) body.steps = Number(f.get("steps"));
    $("#replay-error").textContent = ""; $("#replay-status").textContent = "simulating…";
    clearInterval(timer);
    try {
      const rep = await api(`/champions/${encodeURIComponent(id)}/replays`, { method: "POST", body: JSON.stringify(body) });
      const traj = rep.trajectory, canvas = $("#arena");
      let k = 0;
      const m = rep.metrics;
      timer = setInterval(() => {
        const frame = traj.frames[k];
        drawFrame(canvas, traj, frame);
        $("#replay-status").textContent = `t = ${(frame.step * traj.dt).toFixed(1)} s · collected ${frame.collected} · unpacked ${frame.unpacked}` +
          ` — episode: collected ${m.resources_collected}, unpacked ${m.packages_unpacked}`;
        k = (k + 1) % traj.frames.length;
      }, 50);
      canvas.dataset.frames = traj.frames.length;
    } catch (e) { $("#replay-error").textContent = e.message; $("#replay-status").textContent = ""; }
  });
  $("#replay-video", view).addEventListener("click", async () => {
    // The same episode as the replay form asks for, rendered by the server as an MP4 and saved as a file.
    const f = new FormData($("#replay-form", view));
    const body = { seed: Number(f.get("seed")), every: 10 };
    if (f.get("steps")) body.steps = Number(f.get("steps"));
    $("#replay-error").textContent = ""; $("#replay-status").textContent = "rendering the video…";
    const headers = { "Content-Type": "application/json" };
    if (token()) headers.Authorization = `Bearer ${token()}`;
    const r = await pollWhilePending(await fetch(`${API}/champions/${encodeURIComponent(id)}/videos`, { method: "POST", headers, body: JSON.stringify(body) }), headers);
    if (!r.ok) { $("#replay-error").textContent = `video: ${r.status}`; $("#replay-status").textContent = ""; return; }
    const a = document.createElement("a");
    a.href = URL.createObjectURL(await r.blob());
    a.download = `champion-${id}-seed-${body.seed}.mp4`;
    document.body.append(a); a.click(); a.remove();
    $("#replay-status").textContent = "video saved";
  });
}

// --- analyses --------------------------------------------------------------------------------------
const numbers = (text) => String(text || "").split(/[\s,]+/).filter(Boolean).map(Number);
function showAnalyses(picked) {
  const view = mount("#tpl-analyses");
  if (picked) $("#analysis-form input[name=champions]", view).value = picked;
  $("#analysis-form", view).addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    const body = { champions: numbers(f.get("champions")), layouts: Number(f.get("layouts")), steps: Number(f.get("steps")),
      grid: { robots: numbers(f.get("robots")), arena: f.get("arena"), failures: numbers(f.get("failures")),
              sensor_noise: numbers(f.get("sensor_noise")), actuator_noise: numbers(f.get("actuator_noise")) } };
    try {
      const a = await api("/analyses", { method: "POST", body: JSON.stringify(body) });
      location.hash = `#/analyses/${a.id}`;
    } catch (e) { $("#analysis-error").textContent = e.message; }
  });
  every(3000, async () => {
    const page = await api("/analyses?limit=100");
    const body = $("#analyses-table tbody");
    if (!body) return;  // the answer came after the page was left
    body.replaceChildren(...page.data.map((a) => h("tr", {},
      h("td", {}, h("a", { href: `#/analyses/${encodeURIComponent(a.id)}` }, a.name)),
      h("td", {}, h("span", { class: statusClass(a.status) }, a.status)),
      h("td", {}, `${a.cells_done} / ${a.cells_total}`), h("td", {}, a.world_steps_total.toExponential(2)),
      h("td", {}, new Date(a.created_at).toLocaleString()))));
  });
}
const conditionText = (c) => `${c.robots} robots · ${c.failures} failed · sensor σ ${c.sensor_noise} · wheel σ ${c.actuator_noise}` +
  (c.objects ? ` · ${c.objects[0]}+${c.objects[1]} objects` : "");
const withInterval = (s) => (s.low === null ? fmt(s.mean, 2) : `${fmt(s.mean, 2)} [${fmt(s.low, 2)}, ${fmt(s.high, 2)}]`);
function showAnalysis(id) {
  const view = mount("#tpl-analysis");
  const path = `/analyses/${encodeURIComponent(id)}`;
  let labels = [];
  const update = (a) => {
    if (!$("#analysis-title")) return;  // an answer that came after the page was left
    labels = a.spec.champions.map((c) => c.label);
    $("#analysis-title").textContent = `${a.name}`;
    $("#analysis-summary").replaceChildren(h("span", { class: statusClass(a.status) }, a.status), ` ${a.reason || ""}`,
      ` · ${a.spec.layouts} layouts × ${a.spec.steps} steps · arena for other sizes: ${a.spec.grid.arena}`);
    const frac = a.cells_total ? a.cells_done / a.cells_total : 0;
    $("#analysis-progress-bar").style.width = `${(100 * frac).toFixed(1)}%`;
    $("#analysis-progress-text").textContent = `${a.cells_done} of ${a.cells_total} cells (champion × condition)`;
    $("#analysis-cancel").disabled = ["SUCCEEDED", "FAILED", "CANCELLED"].includes(a.status);
    if (a.summary) showSummary(a);
  };
  const showSummary = (a) => {
    $("#analysis-plots").replaceChildren(...a.plots.map((url) => h("img", { src: url, alt: url.split("/").pop(), class: "plot" })));
    $("#analysis-cells tbody").replaceChildren(...a.summary.rows.map((r) => h("tr", {},
      h("td", {}, r.champion + (r.own ? " (own)" : "")), h("td", {}, conditionText(r.condition)),
      h("td", {}, withInterval(r.resources_collected)), h("td", {}, withInterval(r.resources_collected.versus_own)),
      h("td", {}, withInterval(r.packages_unpacked)), h("td", {}, withInterval(r.packages_unpacked.versus_own)))));
  };
  $("#analysis-cancel").addEventListener("click", async () => { try { update(await api(`${path}/cancel`, { method: "POST" })); } catch (e) { alert(e.message); } });
  api(path).then(update);
  const source = new EventSource(`${API}${path}/events`);
  source.addEventListener("cell", (ev) => {
    const c = JSON.parse(ev.data);
    if (!$("#analysis-cells tbody") || $("#analysis-plots img")) return;  // left, or the finished table is shown
    $("#analysis-cells tbody").append(h("tr", {}, h("td", {}, labels[c.champion] || c.champion), h("td", {}, c.condition),
      h("td", {}, fmt(c.resources_collected, 2)), h("td", {}, ""), h("td", {}, fmt(c.packages_unpacked, 2)), h("td", {}, "")));
  });
  source.addEventListener("status", (ev) => update(Object.assign(JSON.parse(ev.data), { summary: null })));
  source.addEventListener("end", async () => { source.close(); update(await api(path)); });
  cleanup.push(() => source.close());
  return view;
}

// --- routing ---------------------------------------------------------------------------------------
function route() {
  const parts = location.hash.replace(/^#\/?/, "").split("/");
  if (parts[0] === "runs" && parts[1]) return showRun(parts[1]);
  if (parts[0] === "champions") return showChampions();
  if (parts[0] === "compare" && parts[1]) return showCompare(parts[1].split(",").filter(Boolean));
  if (parts[0] === "replay" && parts[1]) return showReplay(parts[1]);
  if (parts[0] === "analyses") return parts[1] && parts[1] !== "new" ? showAnalysis(parts[1]) : showAnalyses(parts[2]);
  return showRuns();
}
window.addEventListener("hashchange", route);
// The choices of every form come from the service's own names (GET /names), never typed out here.
async function fillChoices() {
  const names = await api("/names");
  for (const tpl of document.querySelectorAll("template")) {
    for (const sel of tpl.content.querySelectorAll("select[data-names]")) {
      for (const name of names[sel.dataset.names]) {
        const o = document.createElement("option");
        o.textContent = name;
        if (name === sel.dataset.default) o.defaultSelected = true;  // an attribute: it survives cloning the template
        sel.append(o);
      }
    }
  }
}
window.addEventListener("DOMContentLoaded", async () => {
  const t = $("#token");
  t.value = token();
  t.addEventListener("change", () => localStorage.setItem("swarmevo-token", t.value));
  await fillChoices();
  route();
});
