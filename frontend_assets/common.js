// Shared by the console, history and review pages: API calls, the header, decision-log rendering.
"use strict";

const API = "/api/v1";

function token() { return localStorage.getItem("fsunav-token") || ""; }

async function api(path, opts = {}) {
  const headers = Object.assign({}, opts.headers || {});
  if (token()) headers["Authorization"] = "Bearer " + token();
  if (opts.json !== undefined) { headers["Content-Type"] = "application/json"; opts.body = JSON.stringify(opts.json); }
  const resp = await fetch(API + path, Object.assign({}, opts, { headers }));
  const type = resp.headers.get("content-type") || "";
  const body = type.includes("json") ? await resp.json() : null;
  if (!resp.ok) {
    const detail = body && body.detail ? body.detail : resp.status + " " + resp.statusText;
    const err = new Error(detail); err.status = resp.status; throw err;
  }
  return body;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function fmt(x, digits = 2) { return x === null || x === undefined ? "–" : Number(x).toFixed(digits); }
function when(iso) { return iso ? new Date(iso).toLocaleString() : "–"; }
function goalText(goal) {
  if (!goal) return "?";
  if (goal.kind === "category") return "category: " + goal.category;
  if (goal.kind === "text") return "text: " + goal.text;
  return "image goal";
}
function badge(status) { return el("span", { class: "badge " + status, "data-status": status, text: status }); }
function artifactUrl(missionId, sha) { return `${API}/missions/${missionId}/artifacts/${sha}`; }

function healthText(h) {
  return `missions run on ${h.source === "sim" ? "the embedded simulator" : "the SCRIPTED demo source"} · VLM ${h.vlm} · robot ${h.robot} · ` +
    (h.running ? "1 running · " : "idle · ") + `${h.queue_length} queued`;
}

async function initHeader(current) {
  const nav = document.querySelector("header.top nav");
  for (const [href, name] of [["/", "Console"], ["/missions", "History"]]) {
    nav.append(el("a", { href, "aria-current": href === current ? "page" : null, text: name }));
  }
  const box = document.querySelector("header.top .health");
  const status = el("span", {});
  box.replaceChildren(status);
  try {
    const h = await api("/health");
    status.textContent = healthText(h);
    // keep the queue and the server's reachability honest while the page is open
    setInterval(async () => {
      try { status.textContent = healthText(await api("/health")); } catch (e) { status.textContent = "server unreachable: " + e.message; }
    }, 5000);
    if (h.auth_required) {
      const input = el("input", { type: "password", placeholder: "API token", "aria-label": "API token", value: token() });
      input.addEventListener("change", () => localStorage.setItem("fsunav-token", input.value.trim()));
      box.append(" · ", input);
    }
    return h;
  } catch (e) {
    status.textContent = "server unreachable: " + e.message;
    return null;
  }
}

// One decision-log entry per event that explains a decision; null for the rest.
function logEntry(missionId, ev) {
  const d = ev.data, t = el("span", { class: "t", text: fmt(ev.t, 1) + " s" });
  const li = (cls, ...body) => el("li", { class: cls, "data-seq": ev.seq, "data-type": ev.type }, t, el("div", { class: "body" }, ...body));
  switch (ev.type) {
    case "verification": {
      const crop = d.crop_ref ? el("img", { class: "crop", src: artifactUrl(missionId, d.crop_ref), alt: "candidate crop" }) : null;
      return li(d.verdict, crop,
        el("b", { text: `Stage ${d.stage} ${d.stage === 1 ? "(scene)" : "(instance)"}: ${d.verdict.toUpperCase()}` }),
        ` · ${d.label || "?"}${d.node_id ? " [" + d.node_id + "]" : ""} · ${fmt(d.latency_s, 2)} s`,
        d.reason ? el("div", { text: d.reason }) : null,
        d.answer_text ? el("div", { class: "answer", text: "model: " + d.answer_text }) : null);
    }
    case "cooldown":
      return li("cooldown", el("b", { text: `Cooldown ${d.kind}` }), `: ${d.steps} steps (until step ${d.until_step})`,
        d.reason ? " — " + d.reason : "");
    case "target":
      return li("target", el("b", { text: "Target → " + d.source }),
        d.x !== null && d.x !== undefined ? ` (${fmt(d.x, 1)}, ${fmt(d.y, 1)})` : "", d.reason ? " — " + d.reason : "");
    case "waypoint":
      return li(d.accepted ? "yes" : "no", el("b", { text: `VLM waypoint ${d.accepted ? "accepted" : "rejected"}` }),
        d.x !== null && d.x !== undefined ? ` at (${fmt(d.x, 1)}, ${fmt(d.y, 1)})` : "", d.reason ? " — " + d.reason : "");
    case "vlm.call":
      if (!d.error) return null;
      return li("vlmfail", el("b", { text: "VLM call failed" }), ` (${d.prompt_id}, ${d.backend}): ${d.error}`);
    case "detections":
      if (!d.detections.length) return null;
      return li("detect", el("b", { text: "Detected" }), " " + d.detections.map((x) => `${x.label} ${fmt(x.score, 2)}`).join(", "));
    case "mission.status":
      return li("status", el("b", { text: "Status: " + d.status }), d.message ? " — " + d.message : "");
    case "mission.result":
      return li(d.success ? "yes" : "no", el("b", { text: d.success ? "Result: success" : "Result: failure" }),
        ` · SPL ${fmt(d.spl)} · path ${fmt(d.path_length, 1)} m · ${d.steps} steps · ${d.vlm_calls} VLM calls`,
        d.failure_cause ? " · cause: " + d.failure_cause : "");
    default:
      return null;
  }
}

// Metrics folded from events (the same on the console and in review).
function newMetrics() { return { steps: 0, path: 0, vlm: 0, vlmFailed: 0, t: 0, explored: 0, collisions: 0 }; }
function foldMetrics(m, ev) {
  m.t = Math.max(m.t, ev.t);
  const d = ev.data;
  if (ev.type === "step") { m.steps = d.step + 1; m.path = d.path_length; if (d.collided) m.collisions += 1; }
  else if (ev.type === "vlm.call") { m.vlm += 1; if (d.error) m.vlmFailed += 1; }
  else if (ev.type === "map.update") m.explored = d.explored_m2;
}
function renderMetrics(box, m) {
  const cell = (v, name) => el("div", {}, el("b", { text: v }), el("span", { text: name }));
  box.replaceChildren(cell(m.steps, "steps"), cell(fmt(m.path, 1) + " m", "path length"),
    cell(m.vlm + (m.vlmFailed ? ` (${m.vlmFailed} failed)` : ""), "VLM calls"),
    cell(fmt(m.t, 1) + " s", "elapsed"), cell(fmt(m.explored, 1) + " m²", "explored"), cell(m.collisions, "collisions"));
}

// Camera image with detection boxes (boxes are in the frame's pixel coordinates).
function showCamera(box, missionId, frameRef, detections) {
  if (!frameRef) return;
  let img = box.querySelector("img");
  if (!img) { box.replaceChildren(); img = el("img", { alt: "latest camera frame" }); box.append(img); }
  if (img.dataset.ref !== frameRef) { img.src = artifactUrl(missionId, frameRef); img.dataset.ref = frameRef; }
  box.querySelectorAll(".box").forEach((b) => b.remove());
  if (!detections) return;
  for (const det of detections.detections) {
    const [x1, y1, x2, y2] = det.box, W = detections.width, H = detections.height;
    box.append(el("div", { class: "box", style: `left:${100 * x1 / W}%;top:${100 * y1 / H}%;width:${100 * (x2 - x1) / W}%;height:${100 * (y2 - y1) / H}%` },
      el("span", { text: `${det.label} ${fmt(det.score, 2)}` })));
  }
}

function viserUrl(port) { return `${location.protocol}//${location.hostname}:${port}/`; }
