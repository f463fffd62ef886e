// One trial: play a stimulus video once and take one Left/Right answer.
//
// Timing. The response time runs from the FIRST PRESENTED VIDEO FRAME, taken from
// `video.requestVideoFrameCallback` (its metadata.expectedDisplayTime, the compositor's estimate
// of when the frame reaches the screen; `now` when absent), to the input event's timeStamp. Both
// are DOMHighResTimeStamps on the page's performance timeline; adding performance.timeOrigin
// turns them into client epoch milliseconds. media_time_s is `video.currentTime` at the answer;
// dropped/presented frames come from `getVideoPlaybackQuality()` (presented = total - dropped).
// Answers before the first frame is presented are ignored (the buttons are disabled until then).
// When the video ends it is hidden (the box stays, blank, with "answer now"), so its last frame
// never shows the outcome while answers are still taken.

const KEYS = { ArrowLeft: "left", ArrowRight: "right", a: "left", A: "left", d: "right", D: "right" };

/** Which answer a keydown means, or null (repeats and modified keys mean nothing). */
export function keyAnswer(event) {
  if (event.repeat || event.ctrlKey || event.metaKey || event.altKey) return null;
  return KEYS[event.key] || null;
}

function makeVideo(url) {
  const video = document.createElement("video");
  video.muted = true;
  video.defaultMuted = true;
  video.playsInline = true;
  video.setAttribute("playsinline", "");
  video.setAttribute("muted", "");
  video.controls = false;
  video.loop = false;
  video.autoplay = false;
  video.preload = "auto";
  video.disablePictureInPicture = true;
  video.disableRemotePlayback = true;
  video.setAttribute("controlslist", "nodownload nofullscreen noplaybackrate noremoteplayback");
  video.tabIndex = -1;
  video.addEventListener("contextmenu", (e) => e.preventDefault());
  video.src = url;
  return video;
}

function waitPlayable(video, timeoutMs) {
  return new Promise((resolve, reject) => {
    if (video.readyState >= 3) { resolve(); return; }
    const timer = setTimeout(() => done(new Error("the video did not load in time")), timeoutMs);
    const done = (error) => {
      clearTimeout(timer);
      video.removeEventListener("canplaythrough", ok);
      video.removeEventListener("error", bad);
      error ? reject(error) : resolve();
    };
    const ok = () => done();
    const bad = () => done(new Error(`the video cannot be played (code ${video.error && video.error.code})`));
    video.addEventListener("canplaythrough", ok);
    video.addEventListener("error", bad);
    video.load();
  });
}

/**
 * Run a trial in `box` with the two answer buttons; `onPresented(epochMs)` is called once, when
 * the first frame is presented. Resolves to
 * `{answer, response_ms, media_time_s, dropped_frames, presented_frames,
 *   client_first_frame_at, client_clicked_at, first_frame_media_time_s}`.
 */
export async function runTrial({ box, url, buttons, loadTimeoutMs = 30000, graceMs = 3000, onPresented = null }) {
  box.replaceChildren();
  box.classList.remove("ended");
  const video = makeVideo(url);
  box.append(video);
  for (const b of buttons) b.disabled = true;
  await waitPlayable(video, loadTimeoutMs);

  return new Promise((resolve, reject) => {
    let firstFrame = null;   // {display, mediaTime}: performance-timeline ms, seconds
    let answered = false;
    let timeout = null;

    const onFrame = (now, metadata) => {
      if (firstFrame) return;
      const display = Number.isFinite(metadata.expectedDisplayTime) && metadata.expectedDisplayTime > 0
        ? metadata.expectedDisplayTime : now;
      firstFrame = { display, mediaTime: metadata.mediaTime };
      for (const b of buttons) b.disabled = false;
      // Tell the caller (the server records the presentation; a reload shows the video again).
      if (onPresented) {
        try { onPresented(performance.timeOrigin + display); } catch (error) { console.error(error); }
      }
    };
    if (typeof video.requestVideoFrameCallback === "function") {
      video.requestVideoFrameCallback(onFrame);
    } else {
      // Fallback for browsers without the callback: the first 'playing' event.
      video.addEventListener("playing", () => onFrame(performance.now(), { mediaTime: video.currentTime }), { once: true });
    }

    const finish = (answer, eventTime) => {
      if (answered || !firstFrame) return;
      answered = true;
      clearTimeout(timeout);
      const clicked = Number.isFinite(eventTime) && eventTime > 0 ? eventTime : performance.now();
      const mediaTime = video.currentTime;
      const quality = typeof video.getVideoPlaybackQuality === "function" ? video.getVideoPlaybackQuality() : null;
      const dropped = quality ? quality.droppedVideoFrames : 0;
      const total = quality ? quality.totalVideoFrames : 0;
      video.pause();
      cleanup();
      box.replaceChildren();
      box.classList.remove("ended");
      resolve({
        answer,
        response_ms: Math.max(0, clicked - firstFrame.display),
        media_time_s: Math.max(0, mediaTime),
        dropped_frames: dropped,
        presented_frames: Math.max(0, total - dropped),
        client_first_frame_at: performance.timeOrigin + firstFrame.display,
        client_clicked_at: performance.timeOrigin + clicked,
        first_frame_media_time_s: firstFrame.mediaTime,
      });
    };

    const onKey = (event) => {
      if (document.querySelector("dialog[open]")) return;  // the withdraw dialog has the keys
      const answer = keyAnswer(event);
      if (!answer) return;
      event.preventDefault();
      finish(answer, event.timeStamp);
    };
    const onClick = (event) => finish(event.currentTarget.dataset.answer, event.timeStamp);
    const cleanup = () => {
      document.removeEventListener("keydown", onKey);
      for (const b of buttons) { b.removeEventListener("click", onClick); b.disabled = true; }
    };

    document.addEventListener("keydown", onKey);
    for (const b of buttons) b.addEventListener("click", onClick);
    // When the video ends it is blanked at once (its last frame would show where the agents
    // went while answers are still taken); no answer by `graceMs` later: the time ran out
    // (answer null, scored slow).
    video.addEventListener("ended", () => {
      if (answered) return;
      video.style.visibility = "hidden";
      box.classList.add("ended");
      box.append(Object.assign(document.createElement("p"), {
        className: "ended-note", textContent: "The video has ended: answer now." }));
      timeout = setTimeout(() => finish(null, performance.now()), graceMs);
    });
    video.addEventListener("error", () => {
      if (answered) return;
      cleanup();
      reject(new Error("the video failed while playing"));
    });
    const played = video.play();
    if (played && typeof played.catch === "function") {
      played.catch((error) => { if (!answered) { cleanup(); reject(error); } });
    }
  });
}
