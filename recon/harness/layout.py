"""Where a job puts things: one folder per job (Hydra's output dir)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class JobLayout:
    """``<root>/status.json``, ``metrics.csv``, ``recordings/<scene>.rrd`` and per scene
    ``scenes/<scene>/{init,result}/`` (recon-scene/1), ``stages.json``, ``metrics.json``."""

    root: Path

    @property
    def status(self) -> Path:
        return self.root / "status.json"

    @property
    def metrics_csv(self) -> Path:
        return self.root / "metrics.csv"

    @property
    def recordings(self) -> Path:
        return self.root / "recordings"

    @property
    def scenes(self) -> Path:
        return self.root / "scenes"

    def recording(self, scene: str) -> Path:
        return self.recordings / f"{scene}.rrd"

    def scene(self, scene: str) -> Path:
        return self.scenes / scene

    def init(self, scene: str) -> Path:
        return self.scene(scene) / "init"

    def result(self, scene: str) -> Path:
        return self.scene(scene) / "result"

    def stages(self, scene: str) -> Path:
        return self.scene(scene) / "stages.json"

    def scene_metrics(self, scene: str) -> Path:
        return self.scene(scene) / "metrics.json"
