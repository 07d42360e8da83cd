// The browser glasses page: wires camera, microphone and buttons to the websocket, and shows what
// the service says (transcript, current step, claim states, responses, robot results).
//
// URL parameters: task (checked by the service), fps (frame rate, default 10), handsfree=0 to start
// in push-to-talk mode, speak=0 to keep responses silent.
//
// Push-to-talk: in hands-free mode audio streams all the time and the service's voice-activity
// detector finds utterances. With hands-free off, audio is sent only while the talk button (or the
// space bar) is held, and releasing it sends `input_audio.commit` so the service treats what it got
// as one finished utterance.

import { Connection, encodeFrame, TAG_JPEG, TAG_PCM16, wallNs } from "./protocol.js";
import { AUDIO_RATE, FrameGrabber, Microphone, openMedia } from "./media.js";

const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);

/** What the page knows; exposed as window.inspectGlasses for operators' dev tools and for tests. */
const state = {
  status: "idle",
  session: null,
  connections: 0,
  framesSent: 0,
  audioSent: 0,
  transcripts: [],
  responses: [],
  spoken: 0,
  step: null,
  claims: {},
  results: [],
  errors: [],
  pendingClaim: null, // the claim a confirm/correct button refers to
};

let connection = null;
let grabber = null;
let microphone = null;
let stream = null;
let talking = false;

function setStatus(status) {
  state.status = status;
  const el = $("status");
  el.textContent = status;
  el.dataset.status = status;
  const live = status === "connected";
  for (const id of ["talk", "confirm", "correct", "ask-button"]) $(id).disabled = !live;
}

function item(list, text, attrs = {}) {
  const li = document.createElement("li");
  li.textContent = text;
  for (const [k, v] of Object.entries(attrs)) li.dataset[k] = v;
  $(list).prepend(li);
  while ($(list).children.length > 50) $(list).lastChild.remove();
  return li;
}

function speak(text) {
  if (params.get("speak") === "0" || !("speechSynthesis" in window)) return;
  const utterance = new SpeechSynthesisUtterance(text);
  utterance.lang = "en-US";
  window.speechSynthesis.speak(utterance);
  state.spoken += 1;
}

function showClaim(event) {
  state.claims[event.claim] = event;
  let row = document.querySelector(`#claims tr[data-claim="${CSS.escape(event.claim)}"]`);
  if (!row) {
    row = document.createElement("tr");
    row.dataset.claim = event.claim;
    for (let i = 0; i < 5; i++) row.appendChild(document.createElement("td"));
    $("claims").tBodies[0].appendChild(row);
  }
  row.dataset.state = event.state;
  const cells = row.children;
  cells[0].textContent = event.claim;
  // work done (verified or confirmed) that this frame does not show: say so, not just "insufficient"
  const done = event.held === "supported" && event.state === "insufficient";
  row.dataset.held = event.held || "";
  cells[1].textContent = done ? "insufficient (done, not in view)" : event.state;
  cells[2].textContent = event.g_plus.toFixed(2);
  cells[3].textContent = event.g_minus.toFixed(2);
  cells[4].textContent = event.margin.toFixed(2);
  if (event.state === "insufficient" && !done && !state.pendingClaim) state.pendingClaim = event.claim;
}

function onEvent(event) {
  switch (event.type) {
    case "session.created":
      state.session = event.session;
      state.connections = connection.connections;
      $("session-id").textContent = event.session;
      $("task").textContent = event.task_title || event.task;
      $("connections").textContent = String(state.connections);
      break;
    case "transcript.partial":
      $("transcript-partial").textContent = event.text;
      break;
    case "transcript.final":
      $("transcript-partial").textContent = "";
      state.transcripts.push(event.text);
      item("transcripts", event.text, { utterance: String(event.utterance_id), source: event.source });
      break;
    case "step.proposal": {
      state.step = event.step;
      $("step").textContent = event.step || "-";
      $("step").dataset.step = event.step || "";
      const list = $("step-candidates");
      list.replaceChildren(
        ...event.top_k.map((c) => {
          const li = document.createElement("li");
          li.textContent = `${c.step} ${(100 * c.p).toFixed(0)}%`;
          return li;
        }),
      );
      break;
    }
    case "claim.state":
      showClaim(event);
      break;
    case "response":
      state.responses.push({ text: event.text, kind: event.kind });
      item("responses", event.text, { kind: event.kind });
      if (event.kind === "confirm_request" && event.grounded_on.claims.length) {
        state.pendingClaim = event.grounded_on.claims[0];
      }
      speak(event.text);
      break;
    case "deficit":
      item("robot", `asked the robot to check ${event.deficit.claim}`, { kind: "deficit" });
      break;
    case "inspection.result": {
      const r = event.result;
      state.results.push(r);
      const view = r.view_id ? ` from ${r.view_id}` : "";
      item("robot", `${r.robot} checked ${r.claim}${view}: ${r.state}`, { kind: "result", state: r.state });
      break;
    }
    case "error":
      state.errors.push(event);
      item("errors", `${event.code}: ${event.message}`);
      break;
    default:
      break;
  }
}

function sendAudio(pcm, captureNs) {
  if (!$("hands-free").checked && !talking) return;
  if (connection.sendBinary(encodeFrame(TAG_PCM16, captureNs, pcm))) {
    state.audioSent += 1;
    if (state.audioSent % 25 === 0) $("audio-sent").textContent = String(state.audioSent);
  }
}

function sendFrame(jpeg, captureNs) {
  if (connection.sendBinary(encodeFrame(TAG_JPEG, captureNs, jpeg))) {
    state.framesSent += 1;
    $("frames-sent").textContent = String(state.framesSent);
  }
}

function feedback(value) {
  connection.sendJson({ type: "feedback", value, claim: state.pendingClaim, t_ns: Number(wallNs() / 1000n) * 1000 });
  state.pendingClaim = null;
}

function talk(on) {
  if (on === talking) return;
  talking = on;
  $("talk").classList.toggle("active", on);
  if (!on && !$("hands-free").checked) {
    connection.sendJson({ type: "input_audio.commit", t_ns: Number(wallNs() / 1000n) * 1000 });
  }
}

async function start() {
  $("start").disabled = true;
  try {
    stream = await openMedia();
  } catch (err) {
    $("start").disabled = false;
    setStatus("error");
    item("errors", `camera/microphone: ${err.name}: ${err.message}`);
    return;
  }
  $("preview").srcObject = stream;
  connection = new Connection({
    task: params.get("task"),
    onEvent,
    onStatus: setStatus,
    onOpen: () =>
      connection.sendJson({ type: "session.update", sample_rate: AUDIO_RATE, client: "browser glasses page" }),
  });
  connection.start();
  grabber = new FrameGrabber($("preview"), {
    fps: Number(params.get("fps") || 10),
    canSend: () => connection.canSend(),
    onFrame: sendFrame,
  });
  grabber.start();
  microphone = new Microphone(stream, { onChunk: sendAudio });
  await microphone.start();
  $("stop").disabled = false;
}

async function stop() {
  $("stop").disabled = true;
  grabber?.stop();
  await microphone?.stop();
  connection?.stop();
  for (const track of stream?.getTracks() || []) track.stop();
  $("start").disabled = false;
}

$("start").addEventListener("click", start);
$("stop").addEventListener("click", stop);
$("confirm").addEventListener("click", () => feedback("confirm"));
$("correct").addEventListener("click", () => feedback("correct"));
$("talk").addEventListener("pointerdown", () => talk(true));
for (const ev of ["pointerup", "pointerleave", "pointercancel"]) $("talk").addEventListener(ev, () => talk(false));
document.addEventListener("keydown", (e) => {
  if (e.code === "Space" && e.target === document.body) {
    e.preventDefault();
    talk(true);
  }
});
document.addEventListener("keyup", (e) => {
  if (e.code === "Space" && e.target === document.body) talk(false);
});
$("ask").addEventListener("submit", (e) => {
  e.preventDefault();
  const text = $("question").value.trim();
  if (text && connection.sendJson({ type: "text.query", text })) $("question").value = "";
});
$("hands-free").checked = params.get("handsfree") !== "0";
// Switching hands-free off mid-sentence would leave the service's utterance open, and the next hold
// would continue it across the gap: end it where the streaming stopped.
$("hands-free").addEventListener("change", () => {
  if (!$("hands-free").checked && !talking) {
    connection?.sendJson({ type: "input_audio.commit", t_ns: Number(wallNs() / 1000n) * 1000 });
  }
});

window.inspectGlasses = {
  state,
  drop: () => connection?.drop(),
  microphoneRate: () => microphone?.sampleRate || 0,
};
