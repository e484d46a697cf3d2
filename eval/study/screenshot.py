"""A picture of a study as a rater sees it: the first real trial page, served and opened in
headless Chromium (Debian's, driven by playwright), for reports and READMEs.

The study is copied into a temporary folder first, so the rater the screenshot needs (it must
answer the practice trial to reach a real one) never lands in the study's own responses.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from pathlib import Path

from recon.errors import ReconError

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
RATER = "screenshot"


def start_new_rater(page, rater: str) -> None:
    """On the study's start page: type a new rater id, confirm it, wait for the practice
    trial (a playwright page)."""
    page.fill("#rater", rater)
    page.click("#start-button")
    page.wait_for_selector("#confirm", state="visible")
    page.click("#confirm-yes")
    page.wait_for_function("() => document.body.dataset.trial === 'practice' && "
                           "document.body.dataset.ready === 'yes'")


def screenshot(study: Path, out: Path, width: int = 1400, height: int = 900,
               chromium: Path = CHROMIUM) -> Path:
    """Write a PNG of ``study``'s first real trial page to ``out``."""
    try:
        from playwright.sync_api import sync_playwright
    except ModuleNotFoundError:
        raise ReconError("a study screenshot needs playwright: pip install playwright") from None
    if not chromium.exists():
        raise ReconError(f"{chromium}: no Chromium; install Debian's: apt-get install chromium")
    if not (study / "public" / "trials.json").is_file():
        raise ReconError(f"{study}: not a study folder (no public/trials.json); expected a "
                         "folder written by recon-study build")
    from eval.study.server import make_server

    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "study"
        shutil.copytree(study, copy, ignore=shutil.ignore_patterns("responses.sqlite*"))
        server = make_server(copy, port=0, quiet=True)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=str(chromium), args=ARGS)
                page = browser.new_page(viewport={"width": width, "height": height})
                page.goto(f"http://127.0.0.1:{server.server_address[1]}/")
                start_new_rater(page, RATER)
                page.keyboard.press("ArrowLeft")
                page.wait_for_function("() => document.body.dataset.ready === 'yes' && "
                                       "document.body.dataset.trial !== 'practice'")
                out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(out), full_page=True)
                browser.close()
        finally:
            server.shutdown()
            server.server_close()
    return out
