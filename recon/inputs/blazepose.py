"""BlazePose GHUM (full), the learned person model bundled in the ``mediapipe==0.10.21`` wheel,
run on given person boxes.

MediaPipe's own person detector is face-anchored and finds one person per photo, so it is
skipped: a ``CalculatorGraph`` on the registered landmark subgraph ``PoseLandmarkByRoiCpu``
is fed each box as a square region of interest (``roi_scale`` times the box's long side,
centred on the box; a larger square lets a neighbour lend the person its limbs). Per box it
gives 33 landmarks in image pixels with their visibility, 33 world landmarks (metres, origin
between the hips, axes of the camera: x right, y down, z away from it, at a fixed
average-adult scale) and a soft person mask (0..1, the whole photo) — or nothing, when the
model sees no person in the square. Landmark order: :data:`LANDMARK_NAMES`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from dataclasses import dataclass

import numpy as np

from recon.errors import ReconError

log = logging.getLogger(__name__)
LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
    "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
    "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb", "left_hip",
    "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel",
    "right_heel", "left_foot_index", "right_foot_index",
)  # fmt: skip
# the squares tried, in turn, where the 1.1 x square finds no person (MediaPipe's own
# pipeline grows the person region it finds by 1.25)
RETRY_SCALES = (1.25, 1.5)
MEDIAPIPE_VERSION = "0.10.21"  # the last wheel that ships the .tflite models
_INSTALL = (f'pip install absl-py "attrs>=19.1.0" "flatbuffers>=2.0" "protobuf>=4.25.3,<5" && '
            f"pip install --no-deps mediapipe=={MEDIAPIPE_VERSION}")
_GRAPH = """
input_stream: "image"
input_stream: "roi"
input_side_packet: "model_complexity"
input_side_packet: "enable_segmentation"
output_stream: "landmarks"
output_stream: "world_landmarks"
output_stream: "mask"
node {
  calculator: "PoseLandmarkByRoiCpu"
  input_stream: "IMAGE:image"
  input_stream: "ROI:roi"
  input_side_packet: "MODEL_COMPLEXITY:model_complexity"
  input_side_packet: "ENABLE_SEGMENTATION:enable_segmentation"
  output_stream: "LANDMARKS:landmarks"
  output_stream: "WORLD_LANDMARKS:world_landmarks"
  output_stream: "SEGMENTATION_MASK:mask"
}
"""


@dataclass(frozen=True)
class PoseLandmarks:
    """One person's BlazePose output. image: (33, 2) pixels; depth: (33,) relative depth in
    pixels (the model's z, scaled like x); visibility: (33,) in [0, 1]; world: (33, 3)
    metres; mask: (H, W) float32 in [0, 1] or None."""

    image: np.ndarray
    depth: np.ndarray
    visibility: np.ndarray
    world: np.ndarray
    mask: np.ndarray | None


@contextlib.contextmanager
def _native_log_to_debug():
    """MediaPipe's C++ side writes its start-up notes (TFLite delegate, absl) straight to file
    descriptor 2; they go to this module's debug log instead of the command's stderr."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            for line in sink.read().decode(errors="replace").splitlines():
                log.debug("mediapipe: %s", line)


def _mediapipe():
    try:
        import mediapipe
    except ImportError:
        raise ReconError("person initialiser blazepose: mediapipe is not installed; expected "
                         f"mediapipe {MEDIAPIPE_VERSION} ({_INSTALL}), or --person-init "
                         "silhouette") from None
    if mediapipe.__version__ != MEDIAPIPE_VERSION:
        raise ReconError(f"person initialiser blazepose: mediapipe {mediapipe.__version__} "
                         f"is installed; expected {MEDIAPIPE_VERSION}, the last release that "
                         "ships the BlazePose model files")
    return mediapipe


def roi_square(box: tuple[float, float, float, float], scale: float
               ) -> tuple[float, float, float]:
    """(centre x, centre y, side) in pixels of the square region fed for ``box``."""
    x0, y0, x1, y1 = box
    return 0.5 * (x0 + x1), 0.5 * (y0 + y1), scale * max(x1 - x0, y1 - y0)


class BlazePose:
    """The landmark graph, started once; ``detect(image, boxes)`` per photo."""

    def __init__(self, roi_scale: float = 1.1, segmentation: bool = True):
        mp = _mediapipe()
        from google.protobuf import text_format
        from mediapipe.framework import calculator_pb2
        from mediapipe.python import packet_creator
        from mediapipe.python._framework_bindings import resource_util

        # the graph loads mediapipe/modules/... relative to the package's parent folder
        resource_util.set_resource_dir(os.path.dirname(os.path.dirname(mp.__file__)))
        config = text_format.Parse(_GRAPH, calculator_pb2.CalculatorGraphConfig())
        self._mp, self._packets = mp, packet_creator
        self._out: dict[str, dict[int, object]] = {}
        with _native_log_to_debug():
            self._graph = mp.CalculatorGraph(graph_config=config)
            for stream in ("landmarks", "world_landmarks", "mask"):
                self._graph.observe_output_stream(stream, self._keep)
            self._graph.start_run({"model_complexity": packet_creator.create_int(1),
                                   "enable_segmentation":
                                       packet_creator.create_bool(segmentation)})
        self._time = 0
        self.roi_scale = roi_scale

    def _keep(self, stream: str, packet) -> None:
        self._out.setdefault(stream, {})[packet.timestamp.value] = packet

    def close(self) -> None:
        if self._graph is not None:
            self._graph.close()
            self._graph = None

    def __enter__(self) -> BlazePose:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def detect(self, image: np.ndarray, boxes: list[tuple[float, float, float, float]],
               roi_scale: float | None = None) -> list[PoseLandmarks | None]:
        """Per box (x0, y0, x1, y1 pixels of ``image``, (H, W, 3) uint8 RGB) the person's
        landmarks, or None where the model finds no person in its square (``roi_scale``
        times the box's long side; default ``self.roi_scale``)."""
        if self._graph is None:
            raise ReconError("BlazePose: the graph is closed")
        h, w = image.shape[:2]
        frame = np.ascontiguousarray(image, dtype=np.uint8)
        scale = self.roi_scale if roi_scale is None else roi_scale
        with _native_log_to_debug():
            stamps = self._feed(frame, boxes, w, h, scale)
            self._graph.wait_until_idle()
        return [self._collect(t, w, h) for t in stamps]

    def detect_with_retries(self, image: np.ndarray, boxes: list[tuple[float, float, float, float]],
                            retry_scales: tuple[float, ...] = RETRY_SCALES
                            ) -> tuple[list[PoseLandmarks | None], list[float | None]]:
        """``detect`` at ``self.roi_scale``, then again at each of ``retry_scales`` in turn
        for the boxes still without a person (a larger square shows more context, and
        lets a neighbour lend limbs: check where the landmarks fall). The landmarks and
        the square's scale per box (None where no try found a person)."""
        marks = self.detect(image, boxes)
        scales: list[float | None] = [self.roi_scale if m is not None else None for m in marks]
        for scale in retry_scales:
            todo = [k for k, m in enumerate(marks) if m is None]
            if not todo:
                break
            for k, m in zip(todo, self.detect(image, [boxes[k] for k in todo], scale),
                            strict=True):
                if m is not None:
                    marks[k], scales[k] = m, scale
        return marks, scales

    def _feed(self, frame: np.ndarray, boxes: list, w: int, h: int, scale: float) -> list[int]:
        """Queue the photo with each box's square; their timestamps."""
        from mediapipe.framework.formats import rect_pb2

        stamps = []
        for box in boxes:
            cx, cy, side = roi_square(box, scale)
            rect = rect_pb2.NormalizedRect(x_center=cx / w, y_center=cy / h, width=side / w,
                                           height=side / h, rotation=0.0)
            t = self._time = self._time + 1
            packet = self._packets.create_image_frame(image_format=self._mp.ImageFormat.SRGB,
                                                      data=frame)
            self._graph.add_packet_to_input_stream("image", packet.at(t))
            self._graph.add_packet_to_input_stream("roi",
                                                   self._packets.create_proto(rect).at(t))
            stamps.append(t)
        return stamps

    def _collect(self, t: int, w: int, h: int) -> PoseLandmarks | None:
        from mediapipe.python import packet_getter

        got = {s: self._out.get(s, {}).pop(t, None) for s in ("landmarks", "world_landmarks",
                                                              "mask")}
        if got["landmarks"] is None or got["world_landmarks"] is None:
            return None

        def rows(packet) -> np.ndarray:
            marks = packet_getter.get_proto(packet).landmark
            return np.array([[m.x, m.y, m.z, m.visibility] for m in marks], np.float64)

        image, world = rows(got["landmarks"]), rows(got["world_landmarks"])
        mask = None
        if got["mask"] is not None:
            mask = np.array(packet_getter.get_image(got["mask"]).numpy_view(), np.float32)
            mask = mask.reshape(h, w)
        return PoseLandmarks(image=image[:, :2] * (w, h), depth=image[:, 2] * w,
                             visibility=np.clip(image[:, 3], 0.0, 1.0), world=world[:, :3],
                             mask=mask)
