"""Experiment tracking: the Tracker protocol, a rerun recording per scene, or nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from recon.track.base import NullTracker, Tracker
from recon.track.blueprint import build_blueprint
from recon.track.rerun_tracker import RerunTracker

__all__ = ["NullTracker", "RerunTracker", "Tracker", "build_blueprint", "make_tracker"]


def make_tracker(tracker_cfg: Any, recordings_dir: str | Path,
                 properties: dict[str, Any] | None = None) -> RerunTracker | NullTracker:
    """The tracker ``cfg.tracker`` asks for; rerun recordings go to ``recordings_dir``."""
    if tracker_cfg.kind == "none":
        return NullTracker(log_every=int(tracker_cfg.log_every))
    return RerunTracker(recordings_dir, app_id=str(tracker_cfg.app_id),
                        log_every=int(tracker_cfg.log_every), properties=properties)
