"""``status.json``: what a job did, how it ended, and what it needs to be skipped on a re-run.

A job is ``running`` while it works, then ``ok`` (every scene ok), ``partial`` (some scenes
failed) or ``failed`` (the job itself failed, or every scene did). A re-run with the same
``run_key`` skips an ``ok`` job and, in a ``partial`` one, redoes only the failed scenes.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

JOB_STATES = ("running", "ok", "partial", "failed")


@dataclass(frozen=True)
class SceneStatus:
    name: str
    status: str  # "ok" | "failed"
    seconds: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)  # stage name -> seconds
    error: str | None = None


@dataclass(frozen=True)
class JobStatus:
    status: str
    run_key: str
    code_version: str
    method: str | None = None
    ablation: str | None = None
    iou_threshold: float | None = None
    error: str | None = None
    started: str | None = None  # ISO time
    finished: str | None = None
    seconds: float = 0.0
    scenes: tuple[SceneStatus, ...] = ()
    versions: dict[str, str | None] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()
    skipped_scenes: tuple[str, ...] = ()  # ok scenes reused from an earlier run

    def scene(self, name: str) -> SceneStatus | None:
        return next((s for s in self.scenes if s.name == name), None)

    def with_scene(self, scene: SceneStatus) -> JobStatus:
        others = tuple(s for s in self.scenes if s.name != scene.name)
        return replace(self, scenes=others + (scene,))

    @property
    def n_ok(self) -> int:
        return sum(s.status == "ok" for s in self.scenes)

    def to_json(self) -> dict[str, Any]:
        doc = asdict(self)
        doc["scenes"] = {s["name"]: {k: v for k, v in s.items() if k != "name"}
                         for s in doc["scenes"]}
        return doc

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> JobStatus:
        scenes = tuple(SceneStatus(name=name, **entry) for name, entry in doc["scenes"].items())
        fields = {k: v for k, v in doc.items() if k in cls.__dataclass_fields__}
        fields.update(scenes=scenes, overrides=tuple(doc.get("overrides", ())),
                      skipped_scenes=tuple(doc.get("skipped_scenes", ())))
        return cls(**fields)


def final_state(scenes: tuple[SceneStatus, ...]) -> str:
    """ok when every scene is ok, failed when none is, partial otherwise."""
    n_ok = sum(s.status == "ok" for s in scenes)
    if scenes and n_ok == len(scenes):
        return "ok"
    return "partial" if n_ok else "failed"


def write_status(path: Path, status: JobStatus) -> None:
    """Write atomically: a reader sees the old or the new file, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".status.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(status.to_json(), fh, indent=1)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_status(path: Path) -> JobStatus | None:
    """The status a job left, or None when there is none or it cannot be read."""
    try:
        return JobStatus.from_json(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
