// The console: submit goals, control the running mission, follow it over SSE.
"use strict";

const state = { kind: "category", imageId: null, mission: null, source: null, metrics: newMetrics(), lastDetections: null };
const $ = (id) => document.getElementById(id);

function selectTab(kind, focus) {
  state.kind = kind;
  for (const k of ["category", "text", "image"]) {
    const tab = $("tab-" + k), on = k === kind;
    tab.setAttribute("aria-selected", on); tab.tabIndex = on ? 0 : -1; $("pane-" + k).hidden = !on;
    if (on && focus) tab.focus();
  }
}

function setupTabs() {
  const kinds = ["category", "text", "image"];
  for (const k of kinds) {
    const tab = $("tab-" + k);
    tab.addEventListener("click", () => selectTab(k, false));
    tab.addEventListener("keydown", (e) => {
      const i = kinds.indexOf(state.kind);
      if (e.key === "ArrowRight") { selectTab(kinds[(i + 1) % 3], true); e.preventDefault(); }
      if (e.key === "ArrowLeft") { selectTab(kinds[(i + 2) % 3], true); e.preventDefault(); }
    });
  }
}

async function uploadImage(file) {
  $("form-error").textContent = "";
  state.imageId = null;
  const preview = $("image-preview");
  preview.src = URL.createObjectURL(file); preview.hidden = false;
  $("image-info").textContent = "";
  const form = new FormData(); form.append("file", file);
  try {
    const res = await api("/goal-images", { method: "POST", body: form });
    state.imageId = res.image_id;
    preview.title = `${res.width}x${res.height} px`;
  } catch (e) {
    $("form-error").textContent = "Image refused: " + e.message;
    preview.hidden = true;
  }
}

function chosenSeed() {
  const seed = $("seed").value.trim();
  if (seed !== "") return Number(seed);
  const m = /^seed-(\d+)$/.exec($("scene").value);
  return m ? Number(m[1]) : null;
}

let shots = 0;
async function shoot(again) {
  $("form-error").textContent = ""; $("image-info").textContent = "taking a picture…";
  const seed = chosenSeed();
  if (seed === null) { $("form-error").textContent = "Pictures can be taken in procedural scenes (a seed) only."; $("image-info").textContent = ""; return; }
  shots = again ? shots + 1 : 0;
  try {
    const res = await api("/goal-images/sample", { method: "POST", json: { seed, pick: shots } });
    state.imageId = res.image_id;
    const preview = $("image-preview");
    preview.src = `${API}/goal-images/${res.image_id}`; preview.hidden = false;
    $("image-info").textContent = `a ${res.category} in house ${res.scene_seed} (${res.width}x${res.height} px)`;
    $("shoot-again").hidden = false;
  } catch (e) { $("form-error").textContent = e.message; $("image-info").textContent = ""; }
}

async function submit(ev) {
  ev.preventDefault();
  $("form-error").textContent = "";
  const goal = { kind: state.kind };
  if (state.kind === "category") goal.category = $("category").value.trim();
  if (state.kind === "text") goal.text = $("text-goal").value.trim();
  if (state.kind === "image") {
    if (!state.imageId) { $("form-error").textContent = "Choose a goal image first (it must upload without errors)."; return; }
    goal.image_id = state.imageId;
  }
  const body = { goal, robot: $("robot").value, planner: $("planner").value };
  const seed = $("seed").value.trim();
  if (seed !== "") body.scene = { seed: Number(seed) }; else if ($("scene").value) body.scene = { scene_id: $("scene").value };
  const ms = Number($("max-steps").value); if (ms) body.max_steps = ms;
  if ($("vlm").value.startsWith("sim:")) body.vlm_preset = $("vlm").value.slice(4);
  try {
    const m = await api("/missions", { method: "POST", json: body });
    follow(m);
  } catch (e) { $("form-error").textContent = e.message; }
}

let source = null;
function follow(m) {
  if (source) source.close();
  state.mission = m; state.metrics = newMetrics(); state.lastDetections = null;
  $("log").replaceChildren();
  $("camera").replaceChildren(el("div", { class: "empty", text: "no frame yet" }));
  renderMission(m); renderMetrics($("metrics"), state.metrics);
  source = new EventSource(`${API}/missions/${m.id}/events/stream`);
  source.onmessage = (msg) => onEvent(JSON.parse(msg.data));
  source.addEventListener("end", () => { source.close(); source = null; refresh(); });
  source.onerror = () => { /* EventSource reconnects itself with Last-Event-ID */ };
}

function onEvent(ev) {
  const m = state.mission;
  foldMetrics(state.metrics, ev); renderMetrics($("metrics"), state.metrics);
  const entry = logEntry(m.id, ev);
  if (entry) { const log = $("log"); log.prepend(entry); while (log.children.length > 400) log.lastChild.remove(); }
  if (ev.type === "detections") { state.lastDetections = ev.data; showCamera($("camera"), m.id, ev.data.frame_ref, ev.data); }
  else if (ev.type === "step" && ev.data.frame_ref) {
    const det = state.lastDetections && state.lastDetections.frame_ref === ev.data.frame_ref ? state.lastDetections : null;
    showCamera($("camera"), m.id, ev.data.frame_ref, det);
  }
  if (ev.type === "mission.status") refresh();
}

function renderMission(m) {
  $("m-status").replaceChildren(badge(m.status));
  const parts = [`${m.id} · ${goalText(m.goal)} · ${m.robot} · scene ${JSON.stringify(m.scene)}`];
  if (m.source === "scripted") parts.push("scripted demo source (not the real navigator)");
  if (m.status === "queued") parts.push(`waiting in the queue${m.queue_position ? " at position " + m.queue_position : ""}`);
  if (m.message) parts.push(m.message);
  if (m.result && m.result.failure_cause) parts.push("failure cause: " + m.result.failure_cause);
  $("m-info").replaceChildren(...parts.flatMap((p, i) => (i ? [el("br"), p] : [p])), el("br"),
    el("a", { href: m.links.review, text: "review this mission" }));
  const active = ["running", "paused", "queued", "canceling"].includes(m.status);
  $("pause").disabled = m.status !== "running";
  $("resume").disabled = m.status !== "paused";
  $("cancel").disabled = !active || m.status === "canceling";
}

async function refresh() {
  if (!state.mission) return;
  try { const m = await api(`/missions/${state.mission.id}`); state.mission = m; renderMission(m); } catch (e) { /* keep the last view */ }
}

async function control(verb) {
  $("ctl-error").textContent = "";
  try {
    if (verb === "stop") { const r = await api("/robot/stop", { method: "POST" }); $("ctl-error").textContent = r.stopped ? "" : r.message; }
    else if (state.mission) { const m = await api(`/missions/${state.mission.id}/${verb}`, { method: "POST" }); state.mission = m; renderMission(m); }
  } catch (e) { $("ctl-error").textContent = e.message; }
}

async function init() {
  const h = await initHeader("/");
  setupTabs();
  $("goal-form").addEventListener("submit", submit);
  $("image-file").addEventListener("change", (e) => e.target.files[0] && uploadImage(e.target.files[0]));
  $("shoot").addEventListener("click", () => shoot(false));
  $("shoot-again").addEventListener("click", () => shoot(true));
  for (const v of ["pause", "resume", "cancel", "stop"]) $(v).addEventListener("click", () => control(v));
  renderMetrics($("metrics"), state.metrics);
  const [vocab, scenes] = await Promise.all([api("/vocabulary").catch(() => ({ categories: [] })), api("/scenes").catch(() => ({ items: [] }))]);
  $("vocabulary").replaceChildren(...vocab.categories.map((c) => el("option", { value: c })));
  $("scene").replaceChildren(...scenes.items.map((s) => el("option", { value: s.scene_id, text: s.description || s.scene_id })));
  if (h) {
    const vlms = h.vlm.startsWith("sim:") ? ["sim:default", "sim:perfect", "sim:hard"] : [h.vlm];
    $("vlm").replaceChildren(...vlms.map((v) => el("option", { value: v, text: v, selected: v === h.vlm })));
    $("robot").value = h.robot; $("planner").value = h.planner; $("max-steps").value = h.max_steps;
    if (h.viser_port) $("viser").src = viserUrl(h.viser_port);
    else $("viser").replaceWith(el("div", { class: "msg", text: "The 3-D scene is off on this server." }));
    if (h.running) follow(await api(`/missions/${h.running}`));
    else {
      const page = await api("/missions?limit=1&status=queued&status=paused").catch(() => null);
      if (page && page.items.length) follow(page.items[0]);
    }
  }
}
init();
