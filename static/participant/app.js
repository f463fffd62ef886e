// The participant flow of the legibility study (thesis §5.3.2, Fig 5.7):
// landing → consent (declining ends it) → instructions + one practice trial → the trials, one
// answer each, score after each → debrief with the completion code once the last answer is
// committed. A reload resumes at the next unanswered trial: the session token is kept in
// localStorage under the study slug, and unacknowledged answers are re-sent with their ids.
// The resume secret the server gives at enrolment is kept too: when the token has expired
// (401) the page re-enrols with it (and the Prolific ids) and carries on, resending what was
// pending. Enrolment is retried while the server is busy (429), saying so.

import { $, node } from "../common/dom.js";
import { api, ApiError } from "../common/http.js";
import { StudyStore, enrolWithRetry, flushPending, sendAnswer, sendPresented, uuid4 } from "./outbox.js";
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

/** The Prolific ids of this page's URL, else those enrolled with (kept in the store). */
function prolificIds() {
  const fromQuery = Object.fromEntries(Object.entries(prolific).filter(([, v]) => v));
  return Object.keys(fromQuery).length ? fromQuery : store.prolific;
}

/** The body that enrols, or resumes this participant (with the stored resume secret). */
function enrolmentBody() {
  const body = { consent: true, ...prolificIds() };
  if (store.resumeSecret) body.resume_secret = store.resumeSecret;
  return body;
}

function busy(attempt, waitMs) {
  message("The study is busy", `Many people are starting right now. Waiting for a place… ` +
    `(trying again in ${Math.ceil(waitMs / 1000)} s, attempt ${attempt})`);
}

function keepEnrolment(data) {
  token = data.session_token;
  store.token = token;
  store.resumeSecret = data.resume_secret;
  store.prolific = prolificIds();
}

let renewing = null;
/** The outbox's view of the session: the current token, and a renewal on 401 (the token
 * expired): re-enrol with the resume secret (or the Prolific ids), which resumes this same
 * participant; refused (409: another browser holds it) → the error is thrown. */
const session = {
  get token() { return token; },
  renew() {
    if (!store.resumeSecret && !prolificIds().prolific_pid) {
      return Promise.reject(new ApiError(401, { detail: "Your session has expired and cannot be resumed in this browser." }));
    }
    if (!renewing) {
      const screen = document.body.dataset.screen;
      renewing = enrolWithRetry(slug, enrolmentBody(), (attempt, waitMs) => {
        if (screen !== "trial") $("save-status").textContent = `Reconnecting… (the study is busy, retrying in ${Math.ceil(waitMs / 1000)} s)`;
      }).then((data) => { keepEnrolment(data); return token; })
        .finally(() => { renewing = null; });
    }
    return renewing;
  },
};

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
  try {
    state = await api("/api/session", { sessionToken: token });
  } catch (error) {
    if (!(error instanceof ApiError && error.status === 401)) throw error;
    await session.renew();
    state = await api("/api/session", { sessionToken: token });
  }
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
      presented = sendPresented(session, trial.index, presentationId, atMs);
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
    const ack = await sendAnswer(store, session, body, (attempt, error) => {
      $("save-status").textContent = error && error.status === 429
        ? `Saving… (the server is busy, retry ${attempt})`
        : `Saving… (connection problem, retry ${attempt})`;
    });
    if (ack.conflict || ack.refused) {
      // That trial was answered elsewhere (another tab), or the answer was refused: it was kept
      // for the researcher (quarantine); take the server's word for where we are.
      await refreshState();
      $("save-status").textContent = ack.conflict
        ? "This video was already answered."
        : "This answer could not be counted; it was kept and reported to the researcher.";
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
  const pending = Object.keys(store.pending()).length;
  if (!token && !(pending && (store.resumeSecret || prolificIds().prolific_pid))) return false;
  try {
    if (!token) await session.renew();
    await flushPending(store, session,
      () => message("Reconnecting…", "Saving your last answer, please wait."),
      (ack) => { if (ack && !ack.conflict && !ack.refused) store.setOutcome(ack.trial_index, ack.correct); });
    await refreshState();
    return true;
  } catch (error) {
    if (error instanceof ApiError && error.status === 409) throw error;  // shown by main()
    if (error instanceof ApiError && (error.status === 401 || error.status === 403 || error.status === 404)) {
      store.clear();  // the token only: answers still pending stay in the outbox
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
  try {
    const data = await enrolWithRetry(slug, enrolmentBody(), busy);
    keepEnrolment(data);
    state = data.state;
  } catch (error) {
    if (error instanceof ApiError && error.status === 409) {
      if (/already completed/i.test(error.detail)) {
        message("Already completed", "You have already completed this study. Thank you!");
      } else {
        message("We cannot continue here", error.detail);
      }
      return false;
    }
    if (error instanceof ApiError && error.status === 403) {
      message("This study is closed", "It is not taking new participants at the moment.");
      return false;
    }
    throw error;
  }
  // A returning participant (same PROLIFIC_PID with proof) resumes where they were.
  if (state.completed || (state.answered && state.answered.length > 0)) return true;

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
  if (error instanceof ApiError && error.status === 409) {
    message("We cannot continue here", error.detail);
    return;
  }
  message("Something went wrong", `${error.message || error}. Reload the page to continue where you were.`);
});

export { keyAnswer };
