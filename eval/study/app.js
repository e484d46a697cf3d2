// Forced-choice study page: one trial at a time; the page moves on only after the server
// acknowledges that the answer is stored. Progress lives on the server, so a reload (or
// another browser) with the same id resumes at the first unanswered trial. A new id is
// created only after the person confirms it; a practice trial (never sent) comes first; the
// last answer can be taken back for a few seconds.
"use strict";

const RATER_KEY = "recon-study-rater";
const PRACTICE_KEY = "recon-study-practice:";
const state = { rater: null, trial: null, shownAt: 0, busy: false, practice: false,
                progress: null, last: null, undoTimer: null };
const $ = (id) => document.getElementById(id);

function show(section) {
  for (const id of ["start", "trial", "done"]) $(id).hidden = id !== section;
}

async function fetchJson(url, options) {
  const response = await fetch(url, options);
  let body = {};
  try { body = await response.json(); } catch (err) { body = {}; }
  return { status: response.status, body };
}

function loadImage(img, src) {
  return new Promise((resolve, reject) => {
    img.onload = resolve;
    img.onerror = () => reject(new Error("could not load " + src));
    img.src = src;
  });
}

function practiceDone(rater) {
  return localStorage.getItem(PRACTICE_KEY + rater) === "done";
}

async function render(progress) {
  state.progress = progress;
  if (!progress.next) {
    show("done");
    $("done-text").textContent = `All ${progress.total} trials are answered. You may close this page.`;
    return;
  }
  state.practice = Boolean(progress.practice) && progress.done === 0 && !practiceDone(state.rater);
  state.trial = state.practice ? progress.practice : progress.next;
  $("practice-banner").hidden = !state.practice;
  $("progress").textContent = state.practice ? "practice"
    : `${progress.done + 1} of ${progress.total}`;
  $("who").textContent = `id: ${state.rater}`;
  show("trial");
  setBusy(true);
  await Promise.all([
    loadImage($("img-input"), state.trial.input),
    loadImage($("img-left"), state.trial.left),
    loadImage($("img-right"), state.trial.right),
  ]);
  document.body.dataset.trial = state.trial.id;
  state.shownAt = performance.now();
  setBusy(false);
}

function setBusy(busy) {
  state.busy = busy;
  for (const b of document.querySelectorAll(".choices button")) b.disabled = busy;
  document.body.dataset.ready = busy ? "no" : "yes";
}

async function begin(rater, confirmed = false) {
  $("start-error").textContent = "";
  $("confirm").hidden = true;
  const { status, body } = await fetchJson(`api/progress?rater=${encodeURIComponent(rater)}`);
  if (status !== 200) {
    $("start-error").textContent = body.error || `server answered ${status}`;
    show("start");
    return;
  }
  if (!body.known && !confirmed) {  // an unknown id: a typo, or really a new participant?
    show("start");
    $("confirm-text").textContent = `There is no participant "${rater}" yet. Create it? ` +
      "If you have taken part before, choose No and check your id.";
    $("confirm").hidden = false;
    $("confirm").dataset.rater = rater;
    return;
  }
  if (!body.known) {
    const created = await fetchJson("api/rater", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ rater }),
    });
    if (created.status !== 200) {
      $("start-error").textContent = created.body.error || `server answered ${created.status}`;
      return;
    }
  }
  state.rater = rater;
  localStorage.setItem(RATER_KEY, rater);
  await render(body);
}

async function choose(choice) {
  if (state.busy || !state.trial) return;
  // A focused button would also fire on the key's release: drop focus first.
  if (document.activeElement instanceof HTMLElement) document.activeElement.blur();
  setBusy(true);
  $("trial-error").textContent = "";
  if (state.practice) {  // never sent: the practice trial is not part of the results
    localStorage.setItem(PRACTICE_KEY + state.rater, "done");
    await render(state.progress);
    return;
  }
  const answer = {
    rater: state.rater, trial: state.trial.id, choice,
    time_ms: Math.max(0, Math.round(performance.now() - state.shownAt)),
  };
  try {
    const { status, body } = await fetchJson("api/answer", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(answer),
    });
    if (status === 200 || status === 409) {  // 409: stored earlier (e.g. in another tab)
      if (status === 200) offerUndo(answer.trial, choice, body.undo_window_s);
      await render(body);
      return;
    }
    $("trial-error").textContent = `Not saved (${body.error || status}); please try again.`;
  } catch (err) {
    $("trial-error").textContent = "Not saved (no connection to the server); please try again.";
  }
  setBusy(false);
}

function offerUndo(trial, choice, windowS) {
  clearTimeout(state.undoTimer);
  state.last = { trial };
  $("undo-text").textContent = `Saved: ${choice}.`;
  $("undo-bar").hidden = false;
  // A little under the server's window, so a click the page offers is still accepted.
  state.undoTimer = setTimeout(hideUndo, Math.max(0, (windowS || 0) * 1000 - 500));
}

function hideUndo() {
  clearTimeout(state.undoTimer);
  state.last = null;
  $("undo-bar").hidden = true;
}

async function undo() {
  if (state.busy || !state.last) return;
  const trial = state.last.trial;
  hideUndo();
  setBusy(true);
  const { status, body } = await fetchJson("api/undo", {
    method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ rater: state.rater, trial }),
  });
  if (status === 200) {
    await render(body);  // the undone trial is the first unanswered one again
    return;
  }
  $("trial-error").textContent = "Too late to undo that answer; it is kept.";
  setBusy(false);
}

function onKey(event) {
  if ($("trial").hidden || event.target.tagName === "INPUT") return;
  if (event.key === "u" || event.key === "U") {
    event.preventDefault();
    undo();
    return;
  }
  const choice = { ArrowLeft: "left", ArrowRight: "right", " ": "equal" }[event.key];
  if (choice) {
    event.preventDefault();
    choose(choice);
  }
}

function init() {
  $("start-form").addEventListener("submit", (event) => {
    event.preventDefault();
    begin($("rater").value.trim());
  });
  for (const b of document.querySelectorAll(".choices button")) {
    b.addEventListener("click", () => choose(b.dataset.choice));
  }
  $("undo").addEventListener("click", undo);
  $("confirm-yes").addEventListener("click", () => begin($("confirm").dataset.rater, true));
  $("confirm-no").addEventListener("click", () => {
    $("confirm").hidden = true;
    $("rater").focus();
  });
  for (const id of ["switch", "done-switch"]) {
    $(id).addEventListener("click", () => {
      localStorage.removeItem(RATER_KEY);
      state.rater = null;
      state.trial = null;
      hideUndo();
      $("rater").value = "";
      show("start");
    });
  }
  document.addEventListener("keydown", onKey);
  const saved = localStorage.getItem(RATER_KEY);
  if (saved) {
    $("rater").value = saved;
    begin(saved);
  } else {
    show("start");
  }
}

init();
