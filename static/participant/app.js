// The participant flow of the legibility study (thesis §5.3.2, Fig 5.7):
// landing → consent (declining ends it) → instructions + one practice trial → the trials, one
// answer each, score after each → debrief with the completion code once the last answer is
// committed. A reload resumes at the next unanswered trial: the session token is kept in
// localStorage under the study slug, and unacknowledged answers are re-sent with their ids.

import { $, node } from "../common/dom.js";
import { api, ApiError } from "../common/http.js";
import { StudyStore, flushPending, sendAnswer, sendPresented, uuid4 } from "./outbox.js";
import { runTrial, keyAnswer } from "./trial.js";

const slug = decodeURIComponent(location.pathname.replace(/\/+$/, "").split("/").pop() || "");
const query = new URLSearchParams(location.search);
const prolific = {
  prolific_pid: query.get("PROLIFIC_PID"),
  study_id: query.get("STUDY_ID"),
  session_id: query.get("SESSION_ID"),
};
const store = new StudyStore(slug);

let study = null;     // GET /api/studies/{slug}
let state = null;     // the session state from the server
let token = null;
let correctCount = 0;

function show(name) {
  for (const screen of document.querySelectorAll(".screen")) screen.hidden = screen.dataset.screen !== name;
  document.body.dataset.screen = name;
}

function message(title, text) {
  $("message-title").textContent = title;
  $("message-text").textContent = text;
  show("message");
}

function updateStats() {
  if (!state) return;
  $("stats").hidden = false;
  $("stat-total").textContent = state.trials.length;
  $("stat-trial").textContent = Math.min(state.answered.length + (state.completed ? 0 : 1), state.trials.length);
  $("stat-score").textContent = formatPoints(state.score);
  $("stat-correct").textContent = correctCount;
}

function formatPoints(x) {
  const n = Number(x) || 0;
  return Number.isInteger(n) ? String(n) : n.toFixed(1);
}

/** Resolve when the button is clicked or Space/Enter is pressed. */
function waitGo(button) {
  return new Promise((resolve) => {
    const go = (event) => {
      if (event.type === "keydown" && !(event.key === " " || event.key === "Enter")) return;
      if (event.type === "keydown" && event.repeat) return;
      if (button.disabled) return;
      event.preventDefault();
      document.removeEventListener("keydown", go);
      button.removeEventListener("click", go);
      resolve();
    };
    document.addEventListener("keydown", go);
    button.addEventListener("click", go);
    button.focus({ preventScroll: true });
  });
}

function describeScoring(scoring) {
  if (!scoring || typeof scoring !== "object") return null;
  if (typeof scoring.description === "string") return scoring.description;
  const parts = [];
  if (scoring.max_points !== undefined) {
    parts.push(`a correct answer earns up to ${scoring.max_points} points, fewer the later it comes` +
      (scoring.min_points !== undefined ? ` (at least ${scoring.min_points} before the video ends)` : ""));
  }
  if (scoring.wrong_penalty !== undefined) parts.push(`a wrong answer costs ${scoring.wrong_penalty} points`);
  if (scoring.slow_penalty !== undefined) parts.push(`no answer, or an answer after the video ended, costs ${scoring.slow_penalty} points`);
  return parts.length ? `Scoring: ${parts.join("; ")}.` : null;
}

function answerButtons() {
  return [$("answer-left"), $("answer-right")];
}

async function playOne(url, onPresented = null) {
  show("trial");
  return runTrial({ box: $("video-box"), url, buttons: answerButtons(), onPresented });
}

async function practice() {
  const p = study.practice;
  if (!p || !p.video_url) return;
  $("ready-title").textContent = "Practice video";
  show("ready");
  await waitGo($("ready-go"));
  const result = await playOne(p.video_url);
  $("feedback-title").textContent = "Practice done";
  const truth = p.truth || p.correct_answer;
  let text = result.answer
    ? `You answered ${result.answer} after ${(result.response_ms / 1000).toFixed(2)} s.`
    : "You did not answer in time.";
  if (truth) text += result.answer === truth ? " That was correct." : ` The blue agent passed on red's ${truth}.`;
  $("feedback-text").textContent = `${text} The practice does not count. Now the study begins.`;
  $("save-status").textContent = "";
  $("feedback-next").textContent = "Start the study";
  $("feedback-next").disabled = false;
  show("feedback");
  await waitGo($("feedback-next"));
}

function applyAck(ack) {
  if (!ack || ack.conflict) return;
  if (!state.answered.includes(ack.trial_index)) state.answered.push(ack.trial_index);
  state.score = ack.score;
  state.next_index = ack.next_index;
  state.completed = ack.completed;
  state.completion = ack.completion;
  store.setOutcome(ack.trial_index, ack.correct);
  correctCount = countCorrect();
}

function countCorrect() {
  return Object.values(store.outcomes()).filter(Boolean).length;
}

async function refreshState() {
  state = await api("/api/session", { sessionToken: token });
  correctCount = countCorrect();
  updateStats();
}

async function trials() {
  while (!state.completed && state.next_index !== null && state.next_index !== undefined) {
    const trial = state.trials.find((t) => t.index === state.next_index);
    if (!trial) throw new Error(`trial ${state.next_index} is missing from the session`);
    const position = state.answered.length + 1;
    $("ready-title").textContent = `Video ${position} of ${state.trials.length}`;
    updateStats();
    show("ready");
    await waitGo($("ready-go"));

    // The server counts the page loads that presented this trial's video (a reload shows it
    // again); the report is sent at the first frame, and settled before the answer is sent.
    const presentationId = uuid4();
    let presented = Promise.resolve(null);
    const result = await playOne(trial.video_url, (atMs) => {
      presented = sendPresented(token, trial.index, presentationId, atMs);
    });
    const body = {
      client_answer_id: uuid4(),
      trial_index: trial.index,
      answer: result.answer,
      response_ms: result.response_ms,
      media_time_s: result.media_time_s,
      dropped_frames: result.dropped_frames,
      presented_frames: result.presented_frames,
      client_first_frame_at: result.client_first_frame_at,
      client_clicked_at: result.client_clicked_at,
    };
    store.addPending(body);

    const said = result.answer
      ? `You answered ${result.answer} after ${(result.response_ms / 1000).toFixed(2)} s.`
      : "No answer: the time ran out.";
    $("feedback-title").textContent = result.answer ? `You answered ${result.answer}` : "Time is up";
    $("feedback-text").textContent = said;
    $("save-status").textContent = "Saving…";
    $("save-status").className = "save-status saving";
    $("feedback-next").disabled = true;
    $("feedback-next").textContent = "Next";
    show("feedback");

    await presented;
    const ack = await sendAnswer(store, token, body, (attempt) => {
      $("save-status").textContent = `Saving… (connection problem, retry ${attempt})`;
    });
    if (ack.conflict) {
      // That trial was answered elsewhere (another tab): take the server's word.
      await refreshState();
      $("save-status").textContent = "This video was already answered.";
    } else {
      applyAck(ack);
      updateStats();
      const verdict = ack.correct ? "Correct" : result.answer ? "Wrong" : "Too slow";
      const pts = Number(ack.points) || 0;
      $("feedback-title").textContent = `${verdict}: ${pts >= 0 ? "+" : ""}${formatPoints(pts)} points`;
      $("feedback-text").textContent = `${said} Your score: ${formatPoints(ack.score)}.`;
      $("save-status").textContent = "Saved ✓";
    }
    $("save-status").className = "save-status saved";
    $("feedback-next").textContent = state.completed ? "See your results" : "Next";
    $("feedback-next").disabled = false;
    await waitGo($("feedback-next"));
  }
}

function debrief() {
  updateStats();
  $("final-score").textContent = formatPoints(state.score);
  $("final-correct").textContent = `${correctCount} of ${state.trials.length}`;
  const completion = state.completion;
  if (completion && completion.code) {
    $("completion-code").textContent = completion.code;
    if (completion.redirect_url) {
      $("completion-link").href = completion.redirect_url;
      $("completion-link").hidden = false;
    }
    $("completion").hidden = false;
  }
  show("debrief");
}

async function resume() {
  token = store.token;
  if (!token) return false;
  try {
    await flushPending(store, token,
      () => message("Reconnecting…", "Saving your last answer, please wait."),
      (ack) => { if (ack && !ack.conflict) store.setOutcome(ack.trial_index, ack.correct); });
    await refreshState();
    return true;
  } catch (error) {
    if (error instanceof ApiError && (error.status === 401 || error.status === 403 || error.status === 404)) {
      store.clear();
      token = null;
      return false;
    }
    throw error;
  }
}

async function enrol() {
  show("consent");
  const consent = await new Promise((resolve) => {
    $("consent-yes").addEventListener("click", () => resolve(true), { once: true });
    $("consent-no").addEventListener("click", () => resolve(false), { once: true });
  });
  if (!consent) {
    await api(`/api/studies/${encodeURIComponent(slug)}/declines`, { method: "POST" }).catch(() => {});
    message("Thank you", "You chose not to take part. Nothing about you was recorded; you can close this tab.");
    return false;
  }
  const body = { consent: true };
  for (const [key, value] of Object.entries(prolific)) if (value) body[key] = value;
  try {
    const data = await api(`/api/studies/${encodeURIComponent(slug)}/sessions`, { method: "POST", body });
    token = data.session_token;
    store.token = token;
    state = data.state;
  } catch (error) {
    if (error instanceof ApiError && error.status === 409) {
      message("Already completed", "You have already completed this study. Thank you!");
      return false;
    }
    if (error instanceof ApiError && error.status === 403) {
      message("This study is closed", "It is not taking new participants at the moment.");
      return false;
    }
    throw error;
  }
  // A returning participant (same PROLIFIC_PID, not completed) resumes where they were.
  if (state.answered && state.answered.length > 0) return true;

  $("instructions-text").replaceChildren(
    ...String(study.instructions || "").split(/\n\s*\n/).filter(Boolean).map((para) => node("p", {}, para)),
  );
  const scoring = describeScoring(study.scoring);
  if (scoring) $("scoring-text").textContent = scoring;
  show("instructions");
  await waitGo($("start-practice"));
  await practice();
  return true;
}

async function main() {
  if (!slug) { message("Study not found", "This link does not name a study."); return; }
  try {
    study = await api(`/api/studies/${encodeURIComponent(slug)}`);
  } catch (error) {
    if (error instanceof ApiError && error.status === 404) message("Study not found", "Please check the link.");
    else message("Cannot reach the study server", "Please reload the page in a moment.");
    return;
  }
  document.title = study.title || document.title;
  $("study-title").textContent = study.title || "Study";

  let resumed = await resume();
  if (!resumed) {
    if (study.status !== "open") {
      message("This study is closed", "It is not taking new participants at the moment.");
      return;
    }
    if (!(await enrol())) return;
  }
  updateStats();
  if (!state.completed) await trials();
  if (!state.completed) await refreshState();
  debrief();
}

// Keep arrow keys and space from scrolling the page during the study.
document.addEventListener("keydown", (event) => {
  if ([" ", "ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown"].includes(event.key) && event.target === document.body) {
    event.preventDefault();
  }
});

main().catch((error) => {
  console.error(error);
  message("Something went wrong", `${error.message || error}. Reload the page to continue where you were.`);
});

export { keyAnswer };
