// Shared helpers of the SniffPath pages: the API token, fetch with the error shape, error rendering.
"use strict";

// The token is kept in local storage and mirrored in the sniffpath_token cookie (this site only): the
// viewer's websocket cannot send a header, and the handshake carries the cookie.
function rememberToken(token) {
  if (token) {
    localStorage.setItem("sniffpath.token", token);
    document.cookie = "sniffpath_token=" + encodeURIComponent(token) + "; path=/; SameSite=Strict";
  } else {
    localStorage.removeItem("sniffpath.token");
    document.cookie = "sniffpath_token=; path=/; SameSite=Strict; max-age=0";
  }
}

(function keepTokenFromAddress() {
  // `sniffpath serve` prints http://host:port/#token=...; the fragment never reaches the server.
  const m = location.hash.match(/token=([^&]+)/);
  if (m) {
    history.replaceState(null, "", location.pathname + location.search);
  }
  rememberToken(m ? decodeURIComponent(m[1]) : localStorage.getItem("sniffpath.token") || "");
})();

function apiToken() { return localStorage.getItem("sniffpath.token") || ""; }

function setupTokenField(input) {
  input.value = apiToken();
  input.addEventListener("change", () => rememberToken(input.value.trim()));
}

class ApiError extends Error {
  constructor(status, problems) {
    super(problems.map((p) => (p.path ? p.path + ": " : "") + p.message).join("; "));
    this.status = status;
    this.problems = problems;
  }
}

async function api(method, path, body, headers) {
  const h = Object.assign({}, headers || {});
  const token = apiToken();
  if (token) h["Authorization"] = "Bearer " + token;
  let payload = body;
  if (body !== undefined && !(body instanceof FormData) && !(body instanceof Blob) && typeof body !== "string") {
    h["Content-Type"] = "application/json";
    payload = JSON.stringify(body);
  }
  const r = await fetch(path, { method, headers: h, body: payload });
  if (r.status === 204) return null;
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (e) { data = text; }
  if (!r.ok) {
    let problems = [{ path: "", message: r.status + " " + r.statusText }];
    if (data && Array.isArray(data.detail)) problems = data.detail;
    else if (data && typeof data.detail === "string") problems = [{ path: "", message: data.detail }];
    if (r.status === 401 || r.status === 403) problems.push({ path: "", message: "set an API token with the right role in the field at the top of the page" });
    throw new ApiError(r.status, problems);
  }
  return data;
}

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  return e;
}

function showProblems(box, err) {
  box.replaceChildren();
  if (!err) return;
  const problems = err.problems || [{ path: "", message: String(err.message || err) }];
  const ul = el("ul");
  for (const p of problems) ul.append(el("li", { class: "problem" }, p.path ? el("code", {}, p.path) : "", p.path ? " " : "", p.message));
  box.append(ul);
}

function fmt(x, digits) { return Number(x).toFixed(digits === undefined ? 1 : digits); }
