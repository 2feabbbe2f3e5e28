// The fitting-database editor: list, create, edit (registry data, sealing circles, ports, body), delete, import, export.
"use strict";

const $ = (id) => document.getElementById(id);
let current = null; // the stored fitting type shown (null: a new one)
const view = new PartView($("part"));

async function refreshList(selectId) {
  const types = await api("GET", "/api/fitting-types");
  const list = $("types");
  list.replaceChildren(...types.map((t) => el("li", {
    "data-id": t.id, class: current && current.id === t.id ? "selected" : "",
    onclick: () => open(t.id),
  }, t.name, el("div", { class: "muted" }, `${t.kind}, ${t.tube_od} mm, ${t.n_sealing_features} sealing circle(s)`))));
  if (selectId) await open(selectId);
  return types;
}

function vec(text) { return text.split(",").map((v) => Number(v.trim())); }
function vtext(v) { return (v || []).map((x) => +Number(x).toFixed(4)).join(", "); }

function featureRow(f) {
  const q = f.params || {};
  const row = el("tr", {},
    el("td", {}, el("input", { class: "f-id", value: f.id || "" })),
    el("td", {}, el("input", { class: "f-label wide", value: f.label || "" })),
    el("td", {}, el("input", { class: "f-share", type: "number", step: "0.01", min: "0", max: "1", value: f.leak_share ?? 1 })),
    el("td", {}, el("input", { class: "f-centre wide", value: vtext(q.centre || [0, 0, 0]) })),
    el("td", {}, el("input", { class: "f-radius", type: "number", step: "0.1", min: "0", value: q.radius ?? 3 })),
    el("td", {}, el("input", { class: "f-axis wide", value: vtext(q.axis || [1, 0, 0]) })),
    el("td", {}, el("button", { class: "danger", type: "button", onclick: () => { row.remove(); redraw(); } }, "×")));
  row.addEventListener("input", redraw);
  return row;
}

function readFeatures() {
  return [...$("features").rows].map((r) => ({
    id: r.querySelector(".f-id").value.trim(),
    kind: "circle",
    label: r.querySelector(".f-label").value,
    leak_share: Number(r.querySelector(".f-share").value),
    params: { centre: vec(r.querySelector(".f-centre").value), radius: Number(r.querySelector(".f-radius").value), axis: vec(r.querySelector(".f-axis").value) },
  }));
}

function parseJson(id, what) {
  const text = $(id).value.trim();
  if (!text) return null;
  try { return JSON.parse(text); }
  catch (e) { throw { problems: [{ path: what, message: "not valid JSON: " + e.message }] }; }
}

function readForm() {
  const body = parseJson("f-body", "body");
  const out = {
    name: $("f-name").value.trim(), manufacturer: $("f-manufacturer").value.trim(), kind: $("f-kind").value,
    tube_od: Number($("f-tube-od").value), approximate: $("f-approximate").checked, notes: $("f-notes").value,
    ports: parseJson("f-ports", "ports") || [], sealing_features: readFeatures(),
  };
  if (body && body.kind === "parametric") out.body = body;
  return out;
}

function redraw() {
  let shown = current ? Object.assign({}, current) : {};
  try {
    shown.sealing_features = readFeatures();
    const body = parseJson("f-body", "body");
    if (body) shown.body = body;
    shown.ports = parseJson("f-ports", "ports") || [];
  } catch (e) { /* keep the last good drawing while typing */ }
  view.show(shown);
}

function fill(t) {
  $("form").hidden = false;
  $("detail-title").textContent = t.id ? t.name : "New fitting type";
  $("f-name").value = t.name || "";
  $("f-manufacturer").value = t.manufacturer || "";
  $("f-kind").value = t.kind || "union";
  $("f-tube-od").value = t.tube_od ?? 6.35;
  $("f-approximate").checked = !!t.approximate;
  $("f-notes").value = t.notes || "";
  $("f-ports").value = JSON.stringify(t.ports || [], null, 1);
  const body = t.body && t.body.kind === "parametric" ? { kind: "parametric", sections: t.body.sections } : t.body;
  $("f-body").value = body ? JSON.stringify(body, null, 1) : "";
  $("f-body").disabled = !!(t.body && t.body.kind === "mesh");
  $("features").replaceChildren(...(t.sealing_features || []).map(featureRow));
  $("version").textContent = t.id ? `version ${t.version}` : "not stored yet";
  $("delete").hidden = !t.id;
  redraw();
}

async function open(id) {
  showProblems($("errors"), null);
  current = await api("GET", `/api/fitting-types/${id}`);
  for (const li of $("types").children) li.classList.toggle("selected", li.dataset.id === String(id));
  fill(current);
}

async function save() {
  showProblems($("errors"), null);
  try {
    const data = readForm();
    let stored;
    if (current && current.id) {
      if (current.body && current.body.kind === "mesh") delete data.body;
      stored = await api("PATCH", `/api/fitting-types/${current.id}`, Object.assign({ version: current.version }, data));
    } else {
      stored = await api("POST", "/api/fitting-types", data);
    }
    current = stored;
    // Said once the form shows the stored version again (refreshList re-opens it): an edit made before
    // that would be overwritten by the re-opened form.
    await refreshList(stored.id).catch((err) => showProblems($("errors"), err));
    $("status").textContent = `Saved “${stored.name}” (version ${stored.version}).`;
  } catch (err) { $("status").textContent = "Not saved:"; showProblems($("errors"), err); }
}

async function remove() {
  if (!current || !current.id || !confirm(`Delete “${current.name}”?`)) return;
  try {
    await api("DELETE", `/api/fitting-types/${current.id}?version=${current.version}`);
    $("status").textContent = `Deleted “${current.name}”.`;
    current = null;
    $("form").hidden = true;
    $("detail-title").textContent = "Choose a fitting type";
    await refreshList();
  } catch (err) { showProblems($("errors"), err); }
}

function toCatalogEntry(t) {
  const out = { name: t.name, manufacturer: t.manufacturer, kind: t.kind, tube_od: t.tube_od, approximate: t.approximate, notes: t.notes,
    ports: t.ports, sealing_features: t.sealing_features.map((f) => ({ id: f.id, kind: f.kind, label: f.label, leak_share: f.leak_share, params: f.params })) };
  if (t.body && t.body.kind === "parametric") out.body = { kind: "parametric", sections: t.body.sections };
  return out;
}

async function exportCatalog() {
  const list = await api("GET", "/api/fitting-types");
  const full = [];
  for (const t of list) full.push(toCatalogEntry(await api("GET", `/api/fitting-types/${t.id}`)));
  const blob = new Blob([JSON.stringify({ format: "sniffpath.catalog/1", units: "mm", fitting_types: full }, null, 1)], { type: "application/json" });
  const a = el("a", { href: URL.createObjectURL(blob), download: "sniffpath-catalog.json" });
  document.body.append(a); a.click(); a.remove();
  $("status").textContent = `Exported ${full.length} fitting types.`;
}

async function importCatalog(file) {
  showProblems($("errors"), null);
  let data;
  try { data = JSON.parse(await file.text()); } catch (e) { showProblems($("errors"), { problems: [{ path: "file", message: "not JSON: " + e.message }] }); return; }
  if (!data || data.format !== "sniffpath.catalog/1" || !Array.isArray(data.fitting_types)) {
    showProblems($("errors"), { problems: [{ path: "format", message: "expected a sniffpath.catalog/1 file with fitting_types" }] }); return;
  }
  if (data.units && data.units !== "mm") { showProblems($("errors"), { problems: [{ path: "units", message: "the editor imports catalogues in mm" }] }); return; }
  const existing = Object.fromEntries((await api("GET", "/api/fitting-types")).map((t) => [t.name, t]));
  let created = 0, updated = 0; const problems = [];
  for (const [k, entry] of data.fitting_types.entries()) {
    const body = Object.assign({}, entry);
    if (body.body && body.body.kind !== "parametric") delete body.body;
    try {
      if (existing[entry.name]) { await api("PATCH", `/api/fitting-types/${existing[entry.name].id}`, Object.assign({ version: existing[entry.name].version }, body)); updated++; }
      else { await api("POST", "/api/fitting-types", body); created++; }
    } catch (err) { for (const p of err.problems || []) problems.push({ path: `fitting_types[${k}]` + (p.path ? "." + p.path : ""), message: p.message }); }
  }
  $("status").textContent = `Imported: ${created} created, ${updated} updated` + (problems.length ? `, ${problems.length} problem(s):` : ".");
  if (problems.length) showProblems($("errors"), { problems });
  await refreshList();
}

setupTokenField($("token"));
$("new-type").addEventListener("click", () => { current = null; fill({ sealing_features: [], ports: [] }); });
$("add-feature").addEventListener("click", () => { $("features").append(featureRow({ id: `circle_${$("features").rows.length + 1}`, leak_share: 1 })); redraw(); });
$("save").addEventListener("click", save);
$("delete").addEventListener("click", remove);
$("export-catalog").addEventListener("click", exportCatalog);
$("import-file").addEventListener("change", () => { if ($("import-file").files.length) importCatalog($("import-file").files[0]); $("import-file").value = ""; });
for (const id of ["f-ports", "f-body"]) $(id).addEventListener("input", redraw);
refreshList().catch((err) => showProblems($("errors"), err));
