// Review: the full decision log and metrics of one mission, and a replay through the 3-D scene.
"use strict";

const $ = (id) => document.getElementById(id);
const missionId = decodeURIComponent(location.pathname.split("/").filter(Boolean).pop());
let events = [], playing = null, pending = null, sending = false;

async function loadEvents() {
  let after = 0;
  for (;;) {
    const page = await api(`/missions/${missionId}/events?after_seq=${after}&limit=5000`);
    events.push(...page.items);
    if (page.next_after_seq === null) return;
    after = page.next_after_seq;
  }
}

function renderResult(m) {
  const r = m.result, cell = (v, name) => el("div", {}, el("b", { text: v }), el("span", { text: name }));
  if (!r) { $("r-result").replaceChildren(el("div", { text: "no result recorded" })); return; }
  $("r-result").replaceChildren(cell(r.success ? "success" : "failure", "outcome"), cell(fmt(r.spl), "SPL"),
    cell(fmt(r.path_length, 1) + " m", "path length"), cell(r.collisions, "collisions"), cell(r.vlm_calls, "VLM calls"),
    cell(fmt(r.elapsed_s, 1) + " s", "elapsed"), cell(r.steps, "steps"), cell(fmt(r.vlm_latency_s, 1) + " s", "VLM latency"),
    cell(r.failure_cause || "–", "failure cause"));
}

// The state at a sequence number, computed from the loaded events (camera frame, detections, metrics).
function stateAt(seq) {
  const m = newMetrics(); let frame = null, det = null, t = 0;
  for (const ev of events) {
    if (ev.seq > seq) break;
    foldMetrics(m, ev); t = ev.t;
    if (ev.type === "step" && ev.data.frame_ref) { frame = ev.data.frame_ref; if (det && det.frame_ref !== frame) det = null; }
    if (ev.type === "detections") { det = ev.data; if (ev.data.frame_ref) frame = ev.data.frame_ref; }
  }
  return { m, frame, det, t };
}

async function sendReplay(seq) {
  // one request in flight; the latest position wins
  pending = seq;
  if (sending) return;
  sending = true;
  while (pending !== null) {
    const s = pending; pending = null;
    try { await api(`/missions/${missionId}/replay`, { method: "POST", json: { seq: s } }); $("r-error").textContent = ""; }
    catch (e) { $("r-error").textContent = "Replay: " + e.message; }
  }
  sending = false;
}

function goTo(seq) {
  const slider = $("slider");
  seq = Math.max(Number(slider.min), Math.min(Number(slider.max), seq));
  slider.value = seq;
  const st = stateAt(seq);
  $("pos").textContent = `event ${seq} / ${slider.max} · t = ${fmt(st.t, 1)} s`;
  renderMetrics($("r-metrics"), st.m);
  if (st.frame) showCamera($("camera"), missionId, st.frame, st.det);
  else $("camera").replaceChildren(el("div", { class: "empty", text: "no camera frame recorded yet at this point" }));
  document.querySelectorAll("#log li.active").forEach((li) => li.classList.remove("active"));
  let last = null;
  document.querySelectorAll("#log li").forEach((li) => { if (Number(li.dataset.seq) <= seq) last = li; });
  if (last) last.classList.add("active");
  sendReplay(seq);
}

function togglePlay() {
  if (playing) { clearInterval(playing); playing = null; $("play").textContent = "Play"; return; }
  const slider = $("slider");
  if (Number(slider.value) >= Number(slider.max)) slider.value = slider.min;
  $("play").textContent = "Pause";
  // ~10 events per second: a 500-step mission replays in about a minute
  playing = setInterval(() => {
    const v = Number(slider.value) + 1;
    if (v > Number(slider.max)) { togglePlay(); return; }
    goTo(v);
  }, 100);
}

function addToLog(ev) {
  const li = logEntry(missionId, ev);
  if (!li) return;
  const log = $("log");
  log.querySelectorAll("li.none").forEach((x) => x.remove());
  li.tabIndex = 0;
  li.addEventListener("click", () => goTo(ev.seq));
  li.addEventListener("keydown", (e) => { if (e.key === "Enter") goTo(ev.seq); });
  log.append(li);
}

// A mission still in progress: keep adding its events (the slider stays where the operator left it).
function followLive(afterSeq) {
  const source = new EventSource(`${API}/missions/${missionId}/events/stream?after_seq=${afterSeq}`);
  source.onmessage = (msg) => {
    const ev = JSON.parse(msg.data);
    events.push(ev); addToLog(ev);
    const slider = $("slider"), atEnd = Number(slider.value) >= Number(slider.max);
    slider.max = ev.seq;
    if (atEnd && !playing) goTo(ev.seq);
  };
  source.addEventListener("end", async () => {
    source.close();
    const m = await api(`/missions/${missionId}`);
    $("r-status").replaceChildren(badge(m.status)); renderResult(m);
  });
}

async function init() {
  const h = await initHeader("/missions");
  let m;
  try { m = await api(`/missions/${missionId}`); } catch (e) { $("r-info").textContent = e.message; return; }
  $("r-status").replaceChildren(badge(m.status));
  const lines = [`${m.id} · ${goalText(m.goal)}`, `robot ${m.robot} · planner ${m.planner} · VLM ${m.vlm} · scene ${JSON.stringify(m.scene)}`,
    `created ${when(m.created_at)} · ran ${fmt(m.duration_s, 1)} s`];
  if (m.source === "scripted") lines.push("scripted demo source (not the real navigator)");
  if (m.message) lines.push(m.message);
  if (m.status === "queued") lines.push(`waiting in the queue${m.queue_position ? " at position " + m.queue_position : ""}: nothing recorded yet`);
  else if (["running", "paused", "canceling"].includes(m.status)) lines.push("still in progress: new events are added below as they are recorded");
  $("r-info").replaceChildren(...lines.flatMap((p, i) => (i ? [el("br"), p] : [p])), el("br"),
    el("a", { href: m.links.export, text: "export as JSON Lines" }));
  if (m.goal.kind === "image" && m.goal.image_id) { $("r-goal-image").src = `${API}/goal-images/${m.goal.image_id}`; $("r-goal-image").hidden = false; }
  renderResult(m);
  await loadEvents();
  const log = $("log");
  for (const ev of events) addToLog(ev);
  if (!log.children.length) log.append(el("li", { class: "none", text: "no decisions recorded yet" }));
  const slider = $("slider");
  slider.min = events.length ? events[0].seq : 0; slider.max = events.length ? events[events.length - 1].seq : 0;
  if (!["succeeded", "failed", "canceled", "interrupted"].includes(m.status)) followLive(Number(slider.max));
  slider.addEventListener("input", () => goTo(Number(slider.value)));
  $("prev").addEventListener("click", () => goTo(Number(slider.value) - 1));
  $("next").addEventListener("click", () => goTo(Number(slider.value) + 1));
  $("play").addEventListener("click", togglePlay);
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" || e.target.tagName === "TEXTAREA") return;
    if (e.key === " ") { togglePlay(); e.preventDefault(); }
  });
  if (h && h.replay_viser_port) $("viser").src = viserUrl(h.replay_viser_port);
  else $("viser").replaceWith(el("div", { class: "msg", text: "The 3-D scene is off on this server." }));
  goTo(Number(slider.max));
}
init();
