"""A study's answers as responses rows (the hidden key joined in), and its tally."""

from __future__ import annotations

import json
from pathlib import Path

from eval.forced_choice import ProxyTrial, Response
from eval.study.store import DB_FILE, AnswerStore
from recon.errors import ReconError


def read_key(study: str | Path) -> dict:
    """The hidden key (key.json) of a study folder."""
    file = Path(study) / "key.json"
    if not file.is_file():
        raise ReconError(f"{study}: not a study folder (missing key.json); build one with "
                         "'recon-study build'")
    try:
        doc = json.loads(file.read_text())
        doc["study"], doc["trials"].items()  # noqa: B018 - shape check
    except (json.JSONDecodeError, KeyError, AttributeError, TypeError) as err:
        raise ReconError(f"{file}: malformed study key ({err!r})") from None
    return doc


def study_reference(study: str | Path) -> str | None:
    """The method the study compares every other against, from study.json (None if several)."""
    file = Path(study) / "study.json"
    try:
        return json.loads(file.read_text()).get("reference")
    except (OSError, json.JSONDecodeError, AttributeError):
        return None


def study_responses(study: str | Path) -> tuple[list[Response], list[str]]:
    """Every stored answer as a :class:`Response` carrying methods; notes for answers whose
    trial the key does not know (they are left out)."""
    key = read_key(study)
    db = Path(study) / DB_FILE
    if not db.is_file():
        return [], []
    store = AnswerStore(db)
    try:
        answers = store.all()
    finally:
        store.close()
    rows, notes = [], []
    for a in answers:
        trial = key["trials"].get(a.trial)
        if trial is None:
            notes.append(f"answer of rater '{a.rater}' to unknown trial '{a.trial}' left out")
            continue
        rows.append(Response(key["study"], a.trial, a.rater, trial["left"], trial["right"],
                             a.choice, trial["catch"], a.time_ms, False, a.received))
    return rows, notes


def proxy_trials(study: str | Path) -> list[ProxyTrial]:
    """The study's real (non-catch) trials, for the proxy judge."""
    key = read_key(study)
    return [ProxyTrial(key["study"], trial_id, t["scene"], t["left"], t["right"])
            for trial_id, t in key["trials"].items() if not t["catch"]]
