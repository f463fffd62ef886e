// The participant flow of the legibility study (thesis §5.3.2, Fig 5.7):
// landing → consent (the study's text; declining ends it) → window check (only shown when the
// video and the answer buttons would not fit together) → instructions + one practice trial →
// the trials, one answer each, score after each, a progress bar → debrief with the completion
// code once the last answer is committed, and with a completion URL an automatic return after a
// short countdown (the code shown again to a returning participant). A "Withdraw" button at the
// bottom of every page after consent ends the participation (answers deleted or flagged, as the
// study's policy — stated in its consent — says). `?preview=<token>` runs the flow as a
// researcher's preview (never counted), `?pilot=<key>` (a researcher's pilot link) marks a pilot participant. A reload resumes at the next unanswered trial: the session token is kept in
// localStorage under the study slug, and unacknowledged answers are re-sent with their ids.
// The resume secret the server gives at enrolment is kept too: when the token has expired
// (401) the page re-enrols with it (and the Prolific ids) and carries on, resending what was
// pending. Enrolment is retried while the server is busy (429), saying so.

import { $, node } from "../common/dom.js";
import { api, ApiError, errorText } from "../common/http.js";
import { StudyStore, enrolWithRetry, flushPending, sendAnswer, sendPresented, uuid4 } from "./outbox.js";
import { runTrial, keyAnswer } from "./trial.js";
import { ensureFits, fullscreenAvailable, toggleFullscreen } from "./fit.js";

const slug = decodeURIComponent(location.pathname.replace(/\/+$/, "").split("/").pop() || "");
const query = new URLSearchParams(location.search);
const prolific = {
  prolific_pid: query.get("PROLIFIC_PID"),
  study_id: query.get("STUDY_ID"),
  session_id: query.get("SESSION_ID"),
};
const previewToken = /^[A-Za-z0-9_-]{20,64}$/.test(query.get("preview") || "") ? query.get("preview") : null;
// A researcher's pilot link carries its key (the server checks it: nobody marks itself a pilot).
const pilotKey = /^[A-Za-z0-9_-]{20,64}$/.test(query.get("pilot") || "") ? query.get("pilot") : null;
// A preview keeps its own storage, so it never mixes with a real participation in this browser.
const store = new StudyStore(previewToken ? `${slug}:preview` : slug);
//: Seconds shown before the automatic return to the completion URL.
const REDIRECT_COUNTDOWN_S = 5;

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
  if (previewToken) body.preview_token = previewToken;
  if (pilotKey) body.pilot_key = pilotKey;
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

let withdrawn = false;  // once withdrawn, nothing but the closing message is shown

function show(name) {
  if (withdrawn && name !== "message") return;
  for (const screen of document.querySelectorAll(".screen")) screen.hidden = screen.dataset.screen !== name;
  document.body.dataset.screen = name;
}

/** Say `text` to screen readers (a polite live region outside the screens). */
function announce(text) {
  const region = $("sr-announce");
  region.textContent = "";
  // A new text node after a tick, so the same verdict twice is announced twice.
  setTimeout(() => { region.textContent = text; }, 50);
}

function message(title, text) {
  $("message-title").textContent = title;
  $("message-text").textContent = text;
  show("message");
}

function updateStats() {
  if (!state) return;
  const total = state.trials.length;
  const done = Math.min(state.answered.length, total);
  $("stats").hidden = false;
  $("stat-score").textContent = formatPoints(state.score);
  $("stat-correct").textContent = correctCount;
  const bar = $("progress");
  bar.hidden = false;
  bar.setAttribute("aria-valuemax", String(total));
  bar.setAttribute("aria-valuenow", String(done));
  $("progress-fill").style.width = total ? `${(100 * done) / total}%` : "0%";
  const text = state.completed ? `All ${total} videos done` : `Video ${done + 1} of ${total}`;
  $("progress-text").textContent = text;
  bar.setAttribute("aria-valuetext", text);
}

function formatPoints(x) {
  const n = Number(x) || 0;
  return Number.isInteger(n) ? String(n) : n.toFixed(1);
}

/** Whether a key belongs to a control other than `button` (the withdraw link, the dialog's
 * buttons): keyboard users must be able to reach them past the page-wide Space/Enter. */
function keyForAnotherControl(event, button) {
  if (document.querySelector("dialog[open]")) return true;
  const target = event.target;
  if (!(target instanceof Element) || target === button) return false;
  return target.closest("button, a[href], input, select, textarea, summary, [tabindex]") !== null;
}

/** Resolve when the button is clicked or Space/Enter is pressed. */
function waitGo(button) {
  return new Promise((resolve) => {
    const go = (event) => {
      if (event.type === "keydown" && !(event.key === " " || event.key === "Enter")) return;
      if (event.type === "keydown" && (event.repeat || keyForAnotherControl(event, button))) return;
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
      (scoring.min_points !== undefined ? ` (at least ${scoring.min_points} while the video plays)` : ""));
  }
  if (scoring.wrong_penalty !== undefined) parts.push(`a wrong answer costs ${scoring.wrong_penalty}`);
  if (scoring.slow_penalty !== undefined) parts.push(`no answer, or a correct one after the video ended, costs ${scoring.slow_penalty}`);
  if (!parts.length) return null;
  const floor = scoring.score_floor === 0 ? " Your score never goes below 0." : "";
  return `Points: ${parts.join("; ")}.${floor}`;
}

/** A signed number of points with a real minus sign: "+87", "−20", "0". */
function signedPoints(points) {
  const n = Number(points) || 0;
  return n > 0 ? `+${formatPoints(n)}` : n < 0 ? `\u2212${formatPoints(-n)}` : "0";
}

/** The feedback heading of an acknowledged answer (never "Correct: −20 points"). */
function verdict(ack, answered) {
  const points = `${signedPoints(ack.points)} points`;
  if (ack.correct && Number(ack.points) < 0) return `Correct, but after the video ended: ${points}`;
  if (ack.correct) return `Correct: ${points}`;
  if (!answered) return `No answer in time: ${points}`;
  return `Wrong: ${points}`;
}

// ------------------------------------------------------------------ window check, device

let reported = null;
/** Report the window check's result (once per distinct result) for the researcher's table. */
function reportDevice(result) {
  if (!token || !result) return;
  const body = { window_w: Math.max(1, Math.round(result.window.w)), window_h: Math.max(1, Math.round(result.window.h)),
    device_pixel_ratio: Math.min(10, Math.max(0.1, Number(result.dpr) || 1)), fits: result.fits };
  const key = JSON.stringify(body);
  if (key === reported) return;
  reported = key;
  api("/api/session/device", { method: "POST", body, sessionToken: token }).catch((error) => {
    console.warn("the window report was not stored", error);
  });
}

function windowCheck() {
  return ensureFits(show, reportDevice);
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
  await windowCheck();
  await waitGo($("ready-go"));
  const result = await playOne(p.video_url);
  $("feedback-title").textContent = "Practice done";
  const truth = p.truth || p.correct_answer;
  let text = result.answer
    ? `You answered ${result.answer} after ${(result.response_ms / 1000).toFixed(2)} s.`
    : "You did not answer in time.";
  if (truth) text += result.answer === truth ? " That was correct." : ` The blue agent passed on red's ${truth}.`;
  $("feedback-text").textContent = `${text} The practice does not count. Now the study begins.`;
  announce(`Practice done. ${text}`);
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
    await windowCheck();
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
      const heading = verdict(ack, Boolean(result.answer));
      const floored = Number(ack.score) === 0 && Number(ack.points) < 0 ? " (it never goes below 0)" : "";
      $("feedback-title").textContent = heading;
      $("feedback-text").textContent = `${said} Your score: ${formatPoints(ack.score)}${floored}.`;
      $("save-status").textContent = "Saved ✓";
      announce(`${heading}. Your score: ${formatPoints(ack.score)}.`);
    }
    $("save-status").className = "save-status saved";
    $("feedback-next").textContent = state.completed ? "See your results" : "Next";
    $("feedback-next").disabled = false;
    await waitGo($("feedback-next"));
  }
}

function debrief({ fresh = false } = {}) {
  updateStats();
  $("withdraw-open").hidden = true;  // nothing left to withdraw from the page: ask the researcher
  $("debrief-text").innerHTML = study.debrief_html || "<h1>Thank you!</h1>";
  $("final-score").textContent = formatPoints(state.score);
  $("final-correct").textContent = `${correctCount} of ${state.trials.length}`;
  const completion = state.completion;
  if (completion && completion.code) {
    $("completion-code").textContent = completion.code;
    if (completion.redirect_url) {
      $("completion-link").href = completion.redirect_url;
      const where = destination(completion.redirect_url);
      $("completion-link").textContent = where === "Prolific" ? "Return to Prolific" : `Continue to ${where}`;
      $("completion-link").hidden = false;
      if (fresh && !previewToken) countdown(completion.redirect_url);
    }
    $("completion").hidden = false;
  }
  show("debrief");
  announce(completion && completion.code ? `Thank you. Your completion code is ${completion.code}.` : "Thank you.");
}

/** Where the completion URL goes, in words: "Prolific" only when it is Prolific's (a study may
 * send its participants to another panel or its own page). */
function destination(url) {
  try {
    const host = new URL(url).hostname;
    return /(^|\.)prolific\.(com|co|ac)$/i.test(host) ? "Prolific" : host.replace(/^www\./, "");
  } catch {
    return "the study's next page";
  }
}

/** Count down REDIRECT_COUNTDOWN_S seconds (visible), then go to the completion URL. */
function countdown(url) {
  const line = $("redirect-countdown");
  const where = destination(url);
  const going = where === "Prolific" ? "Returning you to Prolific" : `Taking you to ${where}`;
  let left = REDIRECT_COUNTDOWN_S;
  const tick = () => {
    line.textContent = `${going} in ${left} s… (keep the code above in case the page does not open)`;
    if (left <= 0) {
      line.textContent = `${going}…`;
      location.assign(url);
      return;
    }
    left -= 1;
    setTimeout(tick, 1000);
  };
  line.hidden = false;
  tick();
}

// ------------------------------------------------------------------ withdrawal

const POLICY_WORDS = {
  delete: "All your answers will be deleted. We keep only your Prolific ID (if you came from Prolific) and the time you withdrew, so that the study is not offered to you again.",
  flag: "Your answers will be kept but marked as withdrawn, and left out of every analysis.",
};

function setUpWithdrawal() {
  const dialog = $("withdraw-dialog");
  $("withdraw-policy").textContent = POLICY_WORDS[study.withdrawal_policy] || POLICY_WORDS.delete;
  $("withdraw-open").addEventListener("click", () => {
    $("withdraw-confirm").disabled = false;
    dialog.showModal();
    $("withdraw-cancel").focus();
  });
  $("withdraw-cancel").addEventListener("click", () => dialog.close());
  $("withdraw-confirm").addEventListener("click", async () => {
    $("withdraw-confirm").disabled = true;
    try {
      let reply;
      try {
        reply = await api("/api/session/withdraw", { method: "POST", body: { confirm: true }, sessionToken: token });
      } catch (error) {
        if (!(error instanceof ApiError && error.status === 401)) throw error;
        await session.renew();
        reply = await api("/api/session/withdraw", { method: "POST", body: { confirm: true }, sessionToken: token });
      }
      dialog.close();
      store.clearAll();
      location.replace(`${location.pathname}?withdrawn=${encodeURIComponent(reply.policy)}`);
    } catch (error) {
      $("withdraw-confirm").disabled = false;
      $("withdraw-policy").textContent = `Withdrawing failed (${errorText(error)}). Please try again in a moment.`;
    }
  });
}

function withdrawnMessage(policy) {
  const what = policy === "flag"
    ? "Your answers are kept but marked as withdrawn; they are left out of every analysis."
    : "Your answers have been deleted.";
  message("You have withdrawn from the study",
    `${what} Thank you for your time. If you came from Prolific, please return the study there ` +
    "(\u201cReturn submission\u201d). You can close this tab.");
  withdrawn = true;
}

async function resume() {
  token = store.token;
  const pending = Object.keys(store.pending()).length;
  // Without a token, the resume secret of an earlier enrolment in this browser (the person
  // consented then) or pending answers with the Prolific ids resume silently.
  if (!token && !store.resumeSecret && !(pending && prolificIds().prolific_pid)) return false;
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
  $("consent-text").innerHTML = study.consent_html || "<h1>Consent to take part</h1><p>Do you consent to take part?</p>";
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
      } else if (/withdrawn/i.test(error.detail)) {
        message("You have withdrawn from this study", "You withdrew from this study earlier, so it cannot be taken again. Thank you for your time.");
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
  $("withdraw-open").hidden = false;
  // A returning participant (same PROLIFIC_PID with proof) resumes where they were.
  if (state.completed || (state.answered && state.answered.length > 0)) return true;

  $("instructions-text").innerHTML = study.instructions_html || "";
  const scoring = describeScoring(study.scoring);
  $("scoring-text").replaceChildren(...(scoring ? [node("b", {}, "Points:"), scoring.replace(/^Points:/, "")] : []));
  show("instructions");
  await windowCheck();
  await waitGo($("start-practice"));
  await practice();
  return true;
}

async function main() {
  if (!slug) { message("Study not found", "This link does not name a study."); return; }
  const studyPath = `/api/studies/${encodeURIComponent(slug)}` +
    (previewToken ? `?preview=${encodeURIComponent(previewToken)}` : "");
  try {
    study = await api(studyPath);
  } catch (error) {
    if (error instanceof ApiError && error.status === 404) message("Study not found", "Please check the link.");
    else if (error instanceof ApiError && error.status === 403) message("This preview link has expired", error.detail);
    else message("Cannot reach the study server", "Please reload the page in a moment.");
    return;
  }
  document.title = study.title || document.title;
  $("study-title").textContent = study.title || "Study";
  if (query.has("withdrawn")) { withdrawnMessage(query.get("withdrawn")); return; }
  $("preview-banner").hidden = !study.preview;
  if (fullscreenAvailable()) {
    $("fullscreen").hidden = false;
    $("fullscreen").addEventListener("click", toggleFullscreen);
    $("check-fullscreen").addEventListener("click", toggleFullscreen);
  }
  setUpWithdrawal();

  let resumed = await resume();
  if (!resumed) {
    if (study.status !== "open" && !previewToken) {
      message("This study is closed", "It is not taking new participants at the moment.");
      return;
    }
    if (!(await enrol())) return;
  }
  $("withdraw-open").hidden = false;
  updateStats();
  const fresh = !state.completed;
  if (!state.completed) await trials();
  if (!state.completed) await refreshState();
  debrief({ fresh });
}

// Keep arrow keys and space from scrolling the page during the study.
document.addEventListener("keydown", (event) => {
  if ([" ", "ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown"].includes(event.key) && event.target === document.body) {
    event.preventDefault();
  }
});

main().catch((error) => {
  console.error(error);
  if (withdrawn) return;
  if (error instanceof ApiError && error.status === 409) {
    if (/withdrawn/i.test(error.detail)) {
      message("You have withdrawn from this study", "You withdrew from this study earlier, so it cannot be taken again. Thank you for your time.");
    } else {
      message("We cannot continue here", error.detail);
    }
    return;
  }
  message("Something went wrong", `${error.message || error}. Reload the page to continue where you were.`);
});

export { keyAnswer };
