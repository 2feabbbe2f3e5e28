// The planning page: upload -> plan -> verify -> export, through the REST API.
"use strict";

const FORMATS = ["json", "csv", "ros-pose-array", "ros-path", "urscript", "glb"];
const $ = (id) => document.getElementById(id);
let layouts = [];
let plans = [];

async function refreshLayouts(selectId) {
  layouts = await api("GET", "/api/layouts");
  const body = $("layouts").tBodies[0];
  body.replaceChildren();
  for (const l of layouts) {
    body.append(el("tr", { "data-id": l.id },
      el("td", {}, "#" + l.id), el("td", {}, l.name), el("td", {}, l.pipes), el("td", {}, l.fittings),
      el("td", {}, l.fitting_types.join(", ")), el("td", { class: "muted" }, new Date(l.created_at).toLocaleString()),
      el("td", {}, el("button", { class: "danger", onclick: () => deleteLayout(l.id) }, "Delete"))));
  }
  const sel = $("layout");
  const keep = selectId || sel.value;
  sel.replaceChildren(...layouts.map((l) => el("option", { value: l.id }, `#${l.id} ${l.name}`)));
  if (keep && layouts.some((l) => String(l.id) === String(keep))) sel.value = keep;
  else if (layouts.length) sel.value = layouts[layouts.length - 1].id;
}

async function refreshPlans() {
  plans = await api("GET", "/api/plans");
  const body = $("plans").tBodies[0];
  body.replaceChildren();
  for (const p of plans.slice().reverse()) {
    body.append(el("tr", { "data-id": p.id },
      el("td", {}, `#${p.id} ${p.name}`, p.warnings.length ? el("div", { class: "muted" }, p.warnings.length + " warning(s): " + p.warnings[0]) : null),
      el("td", {}, `${p.sensor}, ${p.min_rate_mln_min} mln/min`), el("td", {}, p.poses),
      el("td", {}, fmt(p.duration_s / 60, 1) + " min"),
      el("td", {}, `${fmt(p.inspection_length_m, 2)} m / ${fmt(p.transit_length_m, 2)} m`),
      el("td", {},
        el("button", { class: "secondary verify", onclick: () => verify(p.id) }, "Verify"), " ",
        el("a", { class: "button secondary", href: `/viewer/plans/${p.id}/`, target: "_blank" }, "Open in viewer"), " ",
        el("button", { class: "danger", onclick: () => deletePlan(p.id) }, "Delete"))));
  }
  const sel = $("export-plan");
  const keep = sel.value;
  sel.replaceChildren(...plans.slice().reverse().map((p) => el("option", { value: p.id }, `#${p.id} ${p.name}`)));
  if (keep && plans.some((p) => String(p.id) === keep)) sel.value = keep;
  updateExportLink();
}

async function upload(file) {
  $("upload-status").textContent = `Uploading ${file.name} …`;
  showProblems($("upload-errors"), null);
  const form = new FormData();
  form.append("file", file, file.name);
  try {
    const stored = await api("POST", "/api/layouts", form);
    $("upload-status").textContent = `Stored “${stored.name}”: ${stored.pipes} pipes, ${stored.fittings} fittings.`;
    await refreshLayouts(stored.id);
  } catch (err) {
    $("upload-status").textContent = `${file.name} was not accepted:`;
    showProblems($("upload-errors"), err);
  }
}

async function deleteLayout(id) {
  if (!confirm(`Delete stored layout #${id}? Plans made from it keep their own copy.`)) return;
  try { await api("DELETE", `/api/layouts/${id}`); await refreshLayouts(); }
  catch (err) { showProblems($("upload-errors"), err); }
}

async function deletePlan(id) {
  if (!confirm(`Delete plan #${id}?`)) return;
  try { await api("DELETE", `/api/plans/${id}`); await refreshPlans(); }
  catch (err) { showProblems($("plan-errors"), err); }
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

async function plan() {
  const button = $("plan-button");
  showProblems($("plan-errors"), null);
  if (!$("layout").value) { showProblems($("plan-errors"), { problems: [{ path: "layout_id", message: "upload a layout first" }] }); return; }
  const body = { layout_id: Number($("layout").value), sensor: $("sensor").value, min_rate_mln_min: Number($("rate").value) };
  if ($("strategy").value) body.strategy = $("strategy").value;
  button.disabled = true;
  const progress = $("plan-progress");
  progress.textContent = "";
  progress.hidden = true;
  $("plan-status").textContent = "Planning …";
  try {
    // A background job (POST /api/plan-jobs): its progress lines show while the plan is made.
    let job = await api("POST", "/api/plan-jobs", body);
    while (job.status === "queued" || job.status === "running") {
      $("plan-status").textContent = job.status === "queued" ? "Waiting for another plan to finish …" : `Planning … ${fmt(job.elapsed_s, 0)} s`;
      if (job.progress.length) { progress.hidden = false; progress.textContent = job.progress.join("\n"); }
      await sleep(500);
      job = await api("GET", job.url);
    }
    if (job.progress.length) { progress.hidden = false; progress.textContent = job.progress.join("\n"); }
    if (job.status === "failed") {
      $("plan-status").textContent = "The plan was refused:";
      showProblems($("plan-errors"), { problems: job.error });
      return;
    }
    const p = job.plan;
    $("plan-status").textContent = `Planned #${p.id} in ${fmt(job.elapsed_s, 1)} s: ${p.poses} poses, ${p.segments} segments, ${fmt(p.duration_s / 60, 1)} min.`;
    await refreshPlans();
    $("export-plan").value = p.id;
    updateExportLink();
  } catch (err) {
    $("plan-status").textContent = "The plan was refused:";
    showProblems($("plan-errors"), err);
  } finally { button.disabled = false; }
}

function pct(x) { return fmt(100 * x, 0) + " %"; }

async function verify(id) {
  $("verify-status").textContent = `Verifying plan #${id} … (simulating every sealing point for every outflow direction)`;
  showProblems($("verify-errors"), null);
  $("verdict").replaceChildren();
  $("features").hidden = true;
  try {
    const r = await api("POST", `/api/plans/${id}/verify`);
    renderReport(id, r);
  } catch (err) {
    $("verify-status").textContent = "Verification failed:";
    showProblems($("verify-errors"), err);
  }
}

function renderReport(id, r) {
  const required = r.required_sm_kons;
  const base = r.baseline_straight;
  $("verify-status").textContent = `Plan #${id}: ${r.sensor}, smallest leak ${r.min_rate_mln_min} mln/min, required SM_kons ≥ ${required}.`;
  const passed = r.features.filter((f) => f.worst_sm_kons >= required).length;
  const v = el("div", { class: "verdict" },
    "Planned path: ", el("span", { class: r.verified ? "ok" : "fail", id: "verdict-plan" }, r.verified ? "VERIFIED" : "NOT VERIFIED"),
    ` — ${passed} of ${r.features.length} sealing features and runs detect the worst-case leak.`);
  $("verdict").append(v);
  const baseByKey = {};
  if (base) {
    for (const f of base.features) baseByKey[f.component_id + "/" + f.feature_id] = f;
    const bp = base.features.filter((f) => f.worst_sm_kons >= required).length;
    $("verdict").append(el("div", { class: "verdict" }, "Plain straight scan at the same speeds: ",
      el("span", { class: base.verified ? "ok" : "fail", id: "verdict-baseline" }, base.verified ? "VERIFIED" : "NOT VERIFIED"),
      ` — ${bp} of ${base.features.length}.`));
  }
  const body = $("features").tBodies[0];
  body.replaceChildren();
  for (const f of r.features) {
    const b = baseByKey[f.component_id + "/" + f.feature_id];
    body.append(el("tr", {},
      el("td", {}, f.component_id), el("td", {}, f.feature_id),
      el("td", { class: f.worst_sm_kons >= required ? "ok" : "fail" }, fmt(f.worst_sm_kons, 2)),
      el("td", {}, `${f.worst_direction_deg}° ${f.worst_geometry || ""}`), el("td", {}, pct(f.detection_probability)),
      el("td", { class: b ? (b.worst_sm_kons >= required ? "ok" : "fail") : "muted" }, b ? fmt(b.worst_sm_kons, 2) : "—"),
      el("td", {}, b ? pct(b.detection_probability) : "—")));
  }
  $("features").hidden = false;
}

function updateExportLink() {
  const id = $("export-plan").value;
  const link = $("export-link");
  if (!id) { link.removeAttribute("href"); return; }
  const q = new URLSearchParams({ frame: $("export-frame").value || "world" });
  link.href = `/api/plans/${id}/exports/${$("export-format").value}?${q}`;
}

async function init() {
  setupTokenField($("token"));
  $("export-format").replaceChildren(...FORMATS.map((f) => el("option", { value: f }, f)));
  for (const id of ["export-plan", "export-format", "export-frame"]) $(id).addEventListener("change", updateExportLink);
  const drop = $("drop");
  drop.addEventListener("click", (e) => { if (e.target === drop) $("file").click(); });
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => { e.preventDefault(); drop.classList.remove("over"); if (e.dataTransfer.files.length) upload(e.dataTransfer.files[0]); });
  $("file").addEventListener("change", () => { if ($("file").files.length) upload($("file").files[0]); $("file").value = ""; });
  $("plan-button").addEventListener("click", plan);
  try {
    const sensors = await api("GET", "/api/sensor-profiles");
    $("sensor").replaceChildren(...sensors.map((s) => el("option", { value: s.name }, `${s.name} (T90 ${s.t90_s} s, delay ${s.delay_s} s)`)));
    if (sensors.some((s) => s.name === "XXS-H2")) $("sensor").value = "XXS-H2";
    await refreshLayouts();
    await refreshPlans();
  } catch (err) { showProblems($("upload-errors"), err); }
}

init();
