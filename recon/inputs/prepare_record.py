"""``prepare.json`` (``recon-prepare/1``): what ``recon-prepare`` read and decided for a scene
folder — the photo, where the focal length came from, the detections file and format, how
many detections were ignored and why, where the people came from — and the score threshold
the run then uses unless ``data.min_score`` is set."""

from __future__ import annotations

import json
from pathlib import Path

from recon.errors import ReconError

FORMAT = "recon-prepare/1"
FILE = "prepare.json"


def scene_min_score(folder: str | Path, configured: float | None) -> float:
    """``configured`` (``data.min_score``), else the scene's own (``prepare.json``'s
    ``min_score``: what recon-prepare was given), else ``DEFAULT_MIN_SCORE``."""
    from recon.config import DEFAULT_MIN_SCORE

    if configured is not None:
        return float(configured)
    record = Path(folder) / FILE
    if record.is_file():
        try:
            value = json.loads(record.read_text()).get("min_score")
        except (json.JSONDecodeError, AttributeError, UnicodeDecodeError):
            raise ReconError(f"{record}: not a valid {FORMAT} record (a JSON object)") \
                from None
        if isinstance(value, int | float) and not isinstance(value, bool) and \
                0.0 <= value <= 1.0:
            return float(value)
    return DEFAULT_MIN_SCORE
