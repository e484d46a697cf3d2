"""The study page's safeguards in headless Chromium: a new id needs confirming, a practice
trial comes first and is never stored, and the last answer can be undone for a short while."""

from __future__ import annotations

import threading

import pytest
from test_study_browser import ARGS, CHROMIUM, wait_next
from test_study_support import make_two_runs

from eval.study import server as server_module
from eval.study.build import BuildSettings, build_study
from eval.study.runs import read_run
from eval.study.server import make_server
from eval.study.store import DB_FILE, AnswerStore

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(),
                                reason="needs Debian's chromium: apt-get install -y chromium")


def stored(study) -> dict[tuple[str, str], str]:
    store = AnswerStore(study / DB_FILE)
    try:
        return {(a.rater, a.trial): a.choice for a in store.all()}
    finally:
        store.close()


@pytest.fixture
def served(tmp_path):
    ours, base = make_two_runs(tmp_path, ["s1", "s2", "s3"])
    study = tmp_path / "study"
    build_study([(read_run(ours), read_run(base))], study,
                BuildSettings(catch_rate=0.0, seed=2, size=64))
    server = make_server(study, port=0, quiet=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield study, f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        server.app.store.close()


def test_confirmation_practice_and_undo(served, monkeypatch):
    playwright = pytest.importorskip("playwright.sync_api")
    study, url = served
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page()
        page.goto(url)
        # An unknown id asks first; "No" creates nothing and keeps the start page.
        page.fill("#rater", "carol")
        page.click("#start-button")
        page.wait_for_selector("#confirm", state="visible")
        assert 'no participant "carol"' in page.inner_text("#confirm-text")
        assert page.is_visible("#start") and not page.is_visible("#trial")
        page.click("#confirm-no")
        assert not page.is_visible("#confirm")
        store = AnswerStore(study / DB_FILE)
        assert not store.known("carol")
        page.click("#start-button")
        page.click("#confirm-yes")
        # The practice trial: first, labelled, with the criteria on screen, never stored.
        page.wait_for_function("() => document.body.dataset.trial === 'practice' && "
                               "document.body.dataset.ready === 'yes'")
        assert store.known("carol")
        assert page.is_visible("#practice-banner") and page.is_visible("#criteria")
        assert "plausible" in page.inner_text("#criteria")
        page.keyboard.press("ArrowRight")
        first = wait_next(page, "practice")
        assert first != "practice" and not page.is_visible("#practice-banner")
        assert page.is_visible("#criteria")  # the criteria stay on screen during trials
        assert stored(study) == {}
        assert page.inner_text("#progress") == "1 of 3"
        # A mistaken key: undo it at once; the same trial comes back and nothing is stored.
        page.keyboard.press("ArrowLeft")
        second = wait_next(page, first)
        assert stored(study) == {("carol", first): "left"}
        assert page.is_visible("#undo-bar")
        page.keyboard.press("u")
        assert wait_next(page, second) == first
        assert stored(study) == {}
        assert page.inner_text("#progress") == "1 of 3"
        page.click("#choose-right")
        assert wait_next(page, first) == second
        assert stored(study) == {("carol", first): "right"}
        # Past the window the page no longer offers undo and the server refuses it.
        monkeypatch.setattr(server_module, "UNDO_WINDOW_S", 0.0)
        page.wait_for_selector("#undo-bar", state="hidden", timeout=15000)
        page.keyboard.press("u")
        assert page.inner_text("#progress") == "2 of 3"
        assert stored(study) == {("carol", first): "right"}
        # A known id goes straight in: no confirmation, no second practice.
        page.click("#switch")
        page.fill("#rater", "carol")
        page.click("#start-button")
        assert wait_next(page, None) == second
        assert not page.is_visible("#confirm") and not page.is_visible("#practice-banner")
        store.close()
        browser.close()


def test_undo_endpoint_window_and_latest_only(served, monkeypatch):
    import json
    import urllib.error
    import urllib.request

    study, url = served

    def post(route: str, doc: dict) -> tuple[int, dict]:
        req = urllib.request.Request(url + route, json.dumps(doc).encode(),
                                     {"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())

    with urllib.request.urlopen(url + "api/progress?rater=dan") as r:
        assert json.loads(r.read())["known"] is False
    status, body = post("api/rater", {"rater": "dan"})
    assert status == 200 and body["known"] and body["practice"]["id"] == "practice"
    first = body["next"]["id"]
    status, body = post("api/answer", {"rater": "dan", "trial": first, "choice": "left",
                                       "time_ms": 5})
    second = body["next"]["id"]
    post("api/answer", {"rater": "dan", "trial": second, "choice": "equal", "time_ms": 5})
    assert post("api/undo", {"rater": "dan", "trial": first})[0] == 409  # not the latest
    assert post("api/undo", {"rater": "dan", "trial": second})[0] == 200
    assert stored(study) == {("dan", first): "left"}
    assert post("api/undo", {"rater": "dan", "trial": "nope"})[0] == 404
    monkeypatch.setattr(server_module, "UNDO_WINDOW_S", 0.0)  # past the window: kept
    assert post("api/undo", {"rater": "dan", "trial": first})[0] == 409
    assert stored(study) == {("dan", first): "left"}
