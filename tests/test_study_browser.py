"""A whole small study driven through headless Chromium, with a resume after reload."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest
from test_study_support import make_two_runs

from eval.study import cli
from eval.study.build import BuildSettings, build_study
from eval.study.runs import read_run
from eval.study.screenshot import start_new_rater as open_as
from eval.study.server import make_server
from eval.study.store import DB_FILE, AnswerStore

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
OURS = "coherent/full"

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(),
                                reason="needs Debian's chromium: apt-get install -y chromium")


def correct_answer(entry: dict) -> str:
    """What a careful rater preferring "ours" answers."""
    catch = entry["catch"]
    if catch == "identical":
        return "equal"
    if catch:
        return "right" if catch == "broken-left" else "left"
    return "left" if entry["left"] == OURS else "right"


def wait_next(page, previous: str | None) -> str | None:
    """Wait for the next trial to be shown (None when the study is done)."""
    page.wait_for_function(
        "prev => !document.getElementById('done').hidden || (document.body.dataset.ready "
        "=== 'yes' && document.body.dataset.trial !== prev)", arg=previous or "")
    if page.is_visible("#done"):
        return None
    return page.evaluate("document.body.dataset.trial")


def start_new_rater(page, rater: str) -> None:
    """Type a new id, confirm its creation, and answer the practice trial."""
    open_as(page, rater)
    assert page.inner_text("#progress") == "practice"
    page.keyboard.press("ArrowLeft")


def test_whole_study_in_chromium_with_resume(tmp_path, capsys):
    playwright = pytest.importorskip("playwright.sync_api")
    ours, base = make_two_runs(tmp_path, ["s1", "s2", "s3", "s4"])
    study = tmp_path / "study"
    build_study([(read_run(ours), read_run(base))], study,
                BuildSettings(catch_rate=0.5, seed=1, size=64))
    key = json.loads((study / "key.json").read_text())["trials"]
    total = len(key)
    server = make_server(study, port=0, quiet=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{server.server_address[1]}/"
    given: dict[tuple[str, str], str] = {}
    try:
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            page = browser.new_page()
            page.goto(url)
            start_new_rater(page, "alice")
            trial, k, first_real = wait_next(page, "practice"), 0, True
            while trial is not None:
                assert page.inner_text("#progress") == f"{k + 1} of {total}"
                answer = correct_answer(key[trial])
                if first_real and not key[trial]["catch"]:
                    answer, first_real = "equal", False  # one tie
                if k % 2:
                    page.click(f"#choose-{answer}")
                else:
                    page.keyboard.press({"left": "ArrowLeft", "right": "ArrowRight",
                                         "equal": " "}[answer])
                given[("alice", trial)] = answer
                trial, k = wait_next(page, trial), k + 1
                if k == 3:  # stop, reload: resumes at the first unanswered trial
                    page.reload()
                    trial = wait_next(page, None)
                    assert page.inner_text("#progress") == f"4 of {total}"
                    assert ("alice", trial) not in given
            assert "All" in page.inner_text("#done-text")

            page.reload()  # a finished rater stays finished
            page.wait_for_selector("#done", state="visible")
            page.goto(url)
            page.wait_for_selector("#done", state="visible")
            page.click("#done-switch")  # the next participant on the same machine
            start_new_rater(page, "bob")  # always "left": fails the identical catch trial
            trial = wait_next(page, "practice")
            while trial is not None:
                page.keyboard.press("ArrowLeft")
                given[("bob", trial)] = "left"
                trial = wait_next(page, trial)
            browser.close()
    finally:
        server.shutdown()
        server.server_close()
        server.app.store.close()

    store = AnswerStore(study / DB_FILE)
    stored = {(a.rater, a.trial): a.choice for a in store.all()}
    store.close()
    assert stored == given

    out = tmp_path / "responses.csv"
    assert cli.main(["export", str(study), "-o", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert len(rows) == 1 + 2 * total and "coherent/full" in rows[1]
    capsys.readouterr()
    assert cli.main(["tally", str(study)]) == 0
    table = capsys.readouterr().out
    real = sum(1 for t in key.values() if not t["catch"])
    # alice: one tie, every other real trial for "ours"; bob excluded by the catch rule.
    wins, ties = real - 1, 1
    score = 100 * (wins + ties / 2) / real
    assert (f"| {OURS} vs independent | people | 1 | {real} | {wins} | {ties} | 0 | {score:.1f} |"
            in table), table
    assert "1 of 2 raters excluded (bob)" in table
