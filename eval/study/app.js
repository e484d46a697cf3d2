// Forced-choice study page: one trial at a time; the page moves on only after the server
// acknowledges that the answer is stored. Progress lives on the server, so a reload (or
// another browser) with the same id resumes at the first unanswered trial.
"use strict";

const RATER_KEY = "recon-study-rater";
const state = { rater: null, trial: null, shownAt: 0, busy: false };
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

async function render(progress) {
  if (!progress.next) {
    show("done");
    $("done-text").textContent = `All ${progress.total} trials are answered. You may close this page.`;
    return;
  }
  state.trial = progress.next;
  $("progress").textContent = `${progress.done + 1} of ${progress.total}`;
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

async function begin(rater) {
  $("start-error").textContent = "";
  const { status, body } = await fetchJson(`api/progress?rater=${encodeURIComponent(rater)}`);
  if (status !== 200) {
    $("start-error").textContent = body.error || `server answered ${status}`;
    show("start");
    return;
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
      await render(body);
      return;
    }
    $("trial-error").textContent = `Not saved (${body.error || status}); please try again.`;
  } catch (err) {
    $("trial-error").textContent = "Not saved (no connection to the server); please try again.";
  }
  setBusy(false);
}

function onKey(event) {
  if ($("trial").hidden || event.target.tagName === "INPUT") return;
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
  for (const id of ["switch", "done-switch"]) {
    $(id).addEventListener("click", () => {
      localStorage.removeItem(RATER_KEY);
      state.rater = null;
      state.trial = null;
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
