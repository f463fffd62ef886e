// The real-crowd form: an ETH/UCY recording and the pedestrian a planner agent replaces.
// The agent takes that pedestrian's time window and goal, so the form proposes the server's
// `suggested` one (a long walk: the first ids of some files are there for under a second) and
// says how far and how long the chosen one walks before anything is sent.

import { $ } from "../common/dom.js";
import { api, errorText } from "../common/http.js";

let crowds = [];

function chosenCrowd() {
  return crowds.find((c) => c.name === $("crowd-scene").value);
}

function crowdHint() {
  const c = chosenCrowd();
  if (!c) return;
  const id = Number($("crowd-id").value);
  const at = c.ids.indexOf(id);
  const who = at < 0
    ? `There is no pedestrian ${$("crowd-id").value} in this recording.`
    : `Pedestrian ${id} walks ${c.metres[at].toFixed(1)} m in ${c.seconds[at].toFixed(1)} s.`;
  $("crowd-hint").textContent = `${c.ids.length} pedestrians, ids ${c.ids[0]}–${c.ids[c.ids.length - 1]} ` +
    `(not every number; ${c.duration.toFixed(0)} s recorded). ${who} ` +
    "A planner agent (the planner above) takes the pedestrian's start, goal and time window; " +
    "everyone else follows the recording.";
  $("crowd-load").disabled = at < 0;
}

function chooseScene() {
  const c = chosenCrowd();
  if (c && c.suggested !== null) $("crowd-id").value = String(c.suggested);
  crowdHint();
}

/** Fill the form from the server's recordings; `load(scene, id)` sends the crowd. */
export async function setUpCrowds(load) {
  $("crowd-scene").addEventListener("change", chooseScene);
  $("crowd-id").addEventListener("input", crowdHint);
  $("crowd-form").addEventListener("submit", (e) => {
    e.preventDefault();
    load($("crowd-scene").value, Number($("crowd-id").value));
  });
  try {
    crowds = (await api("/api/sandbox/crowds")).crowds;
    $("crowd-scene").replaceChildren(...crowds.map((c) => new Option(`${c.name} (${c.ids.length} people)`, c.name)));
    chooseScene();
  } catch (error) {
    $("crowd-hint").textContent = `No recordings: ${errorText(error)}`;
  }
  if (!crowds.length) $("crowd-load").disabled = true;
}
