"""A rerun recording per scene: ``<out_dir>/<scene>.rrd``, replayed with ``rerun <file>``.

Each recording has its own recording id, the job's properties (resolved config, run key)
as recording properties, the camera as a pinhole in the OpenCV (RDF) convention with the
input image, and whatever the stages log. Loss terms are scalar series on a timeline of
their own stage (``humans_iteration``, ``joint_iteration``, ...) and on a global ``step``
timeline, with a ``stage`` text marker where a stage begins. A mesh's topology is logged once
(static) per entity; a later entity of the same instance id (e.g. ``stages/joint/humans/h0``
after ``humans/h0``) reuses it, and later calls log positions only. Static meshes (ground
truth, the initialisation ghost) and text annotations (``annotations/...``) carry no time.
"""

from __future__ import annotations

import math
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from recon.errors import ReconError
from recon.scene import Camera
from recon.track.blueprint import ANNOTATIONS, CAMERA, LOSSES, WORLD, build_blueprint

_PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def stage_timeline(stage: str) -> str:
    """The timeline of one stage's iterations."""
    return f"{stage}_iteration"


class _SceneRecording:
    """The state of one open scene recording."""

    def __init__(self, name: str, stream: rr.RecordingStream, path: Path):
        self.name = name
        self.stream = stream
        self.path = path
        self.depth = 1
        self.step = 0
        self.stage: str | None = None
        self.stages: list[str] = []
        self.meshes: set[str] = set()
        self.faces: dict[str, np.ndarray] = {}  # instance id -> (F, 3) faces
        self.image_folders: list[str] = []


class RerunTracker:
    """Writes one ``.rrd`` file per scene into ``out_dir``.

    ``properties`` (e.g. ``{"config": yaml, "run_key": key}``) go into every recording's
    properties, next to those given to :meth:`start_scene`.
    """

    def __init__(self, out_dir: str | Path, *, app_id: str = "recon", log_every: int = 10,
                 properties: dict[str, Any] | None = None):
        self.out_dir = Path(out_dir)
        self.app_id = app_id
        self.log_every = log_every
        self.properties = dict(properties or {})
        self.written: list[Path] = []
        self._scene: _SceneRecording | None = None

    # -- scene lifetime -------------------------------------------------------------------

    def start_scene(self, scene_name: str, camera: Camera, image: np.ndarray,
                    properties: dict[str, Any] | None = None) -> None:
        if self._scene is not None and self._scene.name == scene_name:
            self._scene.depth += 1
            self._send_properties(properties or {})
            return
        self.close()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / f"{scene_name}.rrd"
        stream = rr.RecordingStream(self.app_id, recording_id=uuid.uuid4().hex)
        stream.save(path, default_blueprint=build_blueprint())  # before anything is logged
        self._scene = _SceneRecording(scene_name, stream, path)
        stream.set_time("step", sequence=0)  # what is logged before the first loss: the init
        stream.send_recording_name(scene_name)
        self._send_properties({**self.properties, "scene": scene_name, **(properties or {})})
        self._log_camera(camera, image)

    def end_scene(self) -> None:
        scene = self._scene
        if scene is None:
            return
        scene.depth -= 1
        if scene.depth <= 0:
            self._finish(scene)

    def close(self) -> None:
        """Close the open scene whatever the nesting (after a failure)."""
        if self._scene is not None:
            self._finish(self._scene)

    def _finish(self, scene: _SceneRecording) -> None:
        self._scene = None
        stream = scene.stream
        stream.send_blueprint(build_blueprint(scene.stages, scene.image_folders))
        stream.flush()
        stream.disconnect()  # writes the footer
        self.written.append(scene.path)

    # -- concepts -------------------------------------------------------------------------

    def log_masks(self, path: str, masks: list[np.ndarray], labels: list[str]) -> None:
        if not masks:
            return
        if len(labels) != len(masks):
            raise ReconError(f"tracker: {len(masks)} masks at '{path}' but {len(labels)} labels")
        segmentation = np.zeros(np.asarray(masks[0]).shape[:2], dtype=np.uint16)
        for class_id, mask in enumerate(masks, start=1):
            segmentation[np.asarray(mask, dtype=bool)] = class_id
        entity = self._entity_2d(path)
        context = [rr.AnnotationInfo(id=i, label=label, color=_PALETTE[(i - 1) % len(_PALETTE)])
                   for i, label in enumerate(labels, start=1)]
        stream = self._open().stream
        stream.log(entity, rr.AnnotationContext(context), static=True)
        stream.log(entity, rr.SegmentationImage(segmentation), static=True)

    def log_image(self, path: str, image: np.ndarray) -> None:
        self._open().stream.log(self._entity_2d(path), rr.Image(np.asarray(image)), static=True)

    def log_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray | None,
                 colour: tuple[int, ...] | None = None) -> None:
        scene = self._open()
        entity = f"{WORLD}/{path.strip('/')}"
        self._topology(scene, entity, faces, colour)
        positions = np.asarray(vertices, dtype=np.float32)
        scene.stream.log(entity, rr.Mesh3D.from_fields(vertex_positions=positions))

    def log_static_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray,
                        colour: tuple[int, ...] | None = None) -> None:
        """A mesh without time (ground truth, the initialisation ghost); ``colour`` may be
        RGBA for a see-through ghost."""
        scene = self._open()
        entity = f"{WORLD}/{path.strip('/')}"
        fields: dict[str, Any] = {"vertex_positions": np.asarray(vertices, dtype=np.float32),
                                  "triangle_indices": np.asarray(faces, dtype=np.uint32)}
        if colour is not None:
            fields["albedo_factor"] = colour
        scene.stream.log(entity, rr.Mesh3D.from_fields(**fields), static=True)
        scene.meshes.add(entity)

    def log_text(self, path: str, text: str, static: bool = False) -> None:
        """A text annotation (e.g. the occluder subset an object was fitted to) at
        ``annotations/<path>``; on the current step unless ``static``."""
        entity = f"{ANNOTATIONS}/{path.strip('/')}"
        self._open().stream.log(entity, rr.TextLog(text, level="INFO"), static=static)

    def _topology(self, scene: _SceneRecording, entity: str, faces: np.ndarray | None,
                  colour: tuple[int, ...] | None) -> None:
        if entity in scene.meshes:
            return
        instance = entity.rsplit("/", 1)[-1]
        if faces is None:
            faces = scene.faces.get(instance)
        if faces is None:
            raise ReconError(f"tracker: the first mesh logged at '{entity}' needs its faces")
        scene.faces.setdefault(instance, np.asarray(faces))
        topology: dict[str, Any] = {"triangle_indices": np.asarray(faces, dtype=np.uint32)}
        if colour is not None:
            topology["albedo_factor"] = colour
        scene.stream.log(entity, rr.Mesh3D.from_fields(**topology), static=True)
        scene.meshes.add(entity)

    def log_losses(self, stage: str, iteration: int, terms: dict[str, float]) -> None:
        scene = self._open()
        stream = scene.stream
        scene.step += 1
        stream.set_time("step", sequence=scene.step)
        if scene.stage is not None and scene.stage != stage:
            stream.disable_timeline(stage_timeline(scene.stage))
        stream.set_time(stage_timeline(stage), sequence=int(iteration))
        if stage != scene.stage:
            scene.stage = stage
            if stage not in scene.stages:
                scene.stages.append(stage)
            stream.log("stage", rr.TextLog(f"stage {stage}", level="INFO"))
        for term, value in terms.items():
            stream.log(f"{LOSSES}/{stage}/{term}", rr.Scalars(float(value)))

    def log_metrics(self, metrics: dict[str, float | None]) -> None:
        stream = self._open().stream
        rows = ["| metric | value |", "|---|---|"]
        for name, value in metrics.items():
            defined = value is not None and math.isfinite(float(value))
            rows.append(f"| {name} | {float(value):.4g} |" if defined else f"| {name} | - |")
            if defined:
                stream.log(f"metrics/{name}", rr.AnyValues(value=float(value)), static=True)
        stream.log("metrics", rr.TextDocument("\n".join(rows), media_type="text/markdown"),
                   static=True)

    # -- plumbing -------------------------------------------------------------------------

    def _open(self) -> _SceneRecording:
        if self._scene is None:
            raise ReconError("tracker: nothing to log into; call start_scene first")
        return self._scene

    def _send_properties(self, properties: dict[str, Any]) -> None:
        if properties:
            values = {key: str(value) for key, value in properties.items()}
            self._open().stream.send_property("recon", rr.AnyValues(**values))

    def _entity_2d(self, path: str) -> str:
        path = path.strip("/")
        if path == "camera" or path.startswith("camera/"):
            return f"{WORLD}/{path}"
        folder = path.rsplit("/", 1)[0] if "/" in path else path
        scene = self._open()
        if folder not in scene.image_folders:
            scene.image_folders.append(folder)
        return path

    def _log_camera(self, camera: Camera, image: np.ndarray) -> None:
        stream = self._open().stream
        stream.log(WORLD, rr.ViewCoordinates.RDF, static=True)
        stream.log(CAMERA, rr.Pinhole(focal_length=camera.f,
                                      principal_point=[camera.cx, camera.cy],
                                      width=camera.width, height=camera.height,
                                      camera_xyz=rr.ViewCoordinates.RDF), static=True)
        stream.log(f"{CAMERA}/image", rr.Image(np.asarray(image)), static=True)
