"""Writing a scene's results into the job folder, and the job's ``metrics.csv``."""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from recon.harness.layout import JobLayout
from recon.scene import Scene
from recon.scene_io import write_scene

METRICS_COLUMNS = ("scene", "metric", "value")


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_scene_outputs(layout: JobLayout, name: str, image: np.ndarray, init: Scene,
                        result: Scene, stages: list[Any]) -> None:
    """``init/`` and ``result/`` in recon-scene/1 (with image.png) and ``stages.json``."""
    for folder, scene in ((layout.init(name), init), (layout.result(name), result)):
        write_scene(scene if scene.image is not None else replace(scene, image=image), folder)
    records = [{"name": s.name, "seconds": float(s.seconds),
                "history": {term: [float(v) for v in values]
                            for term, values in s.history.items()},
                **({"meta": s.meta} if getattr(s, "meta", None) else {})} for s in stages]
    _atomic_write_text(layout.stages(name), json.dumps(records, indent=1))


def _clean(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def write_scene_metrics(layout: JobLayout, name: str, metrics: dict[str, Any]) -> None:
    doc = {metric: _clean(value) for metric, value in metrics.items()}
    _atomic_write_text(layout.scene_metrics(name), json.dumps(doc, indent=1))


def read_scene_metrics(layout: JobLayout, name: str) -> dict[str, float | None]:
    return json.loads(layout.scene_metrics(name).read_text())


def write_metrics_csv(layout: JobLayout, scenes: list[str]) -> int:
    """One row per scene x metric from the scenes' ``metrics.json``; None -> empty cell.
    Returns the number of rows."""
    rows = []
    for name in scenes:
        if not layout.scene_metrics(name).is_file():
            continue
        for metric, value in read_scene_metrics(layout, name).items():
            rows.append((name, metric, "" if value is None else repr(float(value))))
    layout.root.mkdir(parents=True, exist_ok=True)
    tmp = layout.metrics_csv.with_name(f".metrics.{os.getpid()}.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(METRICS_COLUMNS)
        writer.writerows(rows)
    tmp.replace(layout.metrics_csv)
    return len(rows)
