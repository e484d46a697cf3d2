"""RerunTracker writes real recordings that `rerun rrd verify` accepts and that read back."""

from __future__ import annotations

import functools
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from recon.config import compose_config as compose_fresh
from recon.errors import ReconError
from recon.scene import Camera
from recon.track import NullTracker, RerunTracker, build_blueprint, make_tracker

RERUN = Path(sys.executable).parent / "rerun"
ITERATIONS = 6


@functools.cache
def _composed(overrides: tuple[str, ...], hydra: bool):
    return compose_fresh(overrides, return_hydra_config=hydra)


def compose_config(overrides=(), return_hydra_config=False):
    """Compose once per distinct override list (composition is slow); hand out copies."""
    return _composed(tuple(overrides), return_hydra_config).copy()


def verify(path: Path) -> None:
    done = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr


def read_chunks(path: Path):
    """entity path -> list of (is_static, timelines, rows)."""
    found = defaultdict(list)
    for chunk in RrdReader(path).stream():
        found[chunk.entity_path].append((chunk.is_static, set(chunk.timeline_names),
                                         chunk.num_rows))
    return found


def tetrahedron():
    vertices = np.array([[0, 0, 2], [0.1, 0, 2], [0, 0.1, 2], [0, 0, 2.1]], np.float32)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int64)
    return vertices, faces


def log_scene(tracker: RerunTracker, name: str) -> None:
    camera = Camera.default(64, 48)
    image = np.full((48, 64, 3), 90, np.uint8)
    tracker.start_scene(name, camera, image, {"method": "ours"})
    person = np.zeros((48, 64), bool)
    person[10:40, 5:20] = True
    bench = np.zeros((48, 64), bool)
    bench[30:45, 15:60] = True
    tracker.log_masks("camera/masks", [person, bench & ~person], ["h0 person", "o1 bench"])
    tracker.log_image("objects/o1/subset_1/inpainted", image)
    tracker.log_masks("objects/o1/subset_1/mask", [bench], ["o1 bench"])
    vertices, faces = tetrahedron()
    tracker.log_mesh("humans/h0", vertices, faces, colour=(200, 80, 80))
    tracker.log_mesh("objects/o1", vertices + [0.3, 0, 0], faces)
    for i in range(ITERATIONS):
        tracker.log_losses("humans", i, {"collision": 1.0 / (i + 1), "depth": 0.5 - 0.01 * i})
        if i % tracker.log_every == 0:
            tracker.log_mesh("humans/h0", vertices + [0, 0, 0.01 * i], None)
    for i in range(3):
        tracker.log_losses("joint", i, {"occ_sil": 2.0 - i})
    tracker.log_metrics({"E_H-col": 12.5, "E_HO-depth": None})
    tracker.end_scene()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("recordings")
    tracker = RerunTracker(out, log_every=2, properties={"config": "method: ours",
                                                         "run_key": "abc123"})
    log_scene(tracker, "scene_a")
    log_scene(tracker, "scene_b")
    return tracker


def test_one_verified_recording_per_scene_with_its_own_id(recording):
    assert [p.name for p in recording.written] == ["scene_a.rrd", "scene_b.rrd"]
    for path in recording.written:
        verify(path)
    ids = {RrdReader(p).recordings()[0].recording_id for p in recording.written}
    assert len(ids) == 2
    assert RrdReader(recording.written[0]).blueprints(), "the layout travels with the file"


def test_camera_image_masks_and_subset_images_are_static(recording):
    chunks = read_chunks(recording.written[0])
    for entity in ("/world", "/world/camera", "/world/camera/image", "/world/camera/masks",
                   "/objects/o1/subset_1/inpainted", "/objects/o1/subset_1/mask"):
        assert entity in chunks, entity
        assert all(static for static, _, _ in chunks[entity]), entity


def test_mesh_topology_is_logged_once_then_positions_every_log_every(recording):
    chunks = read_chunks(recording.written[0])["/world/humans/h0"]
    static_rows = sum(rows for static, _, rows in chunks if static)
    temporal_rows = sum(rows for static, _, rows in chunks if not static)
    assert static_rows == 1
    assert temporal_rows == 1 + ITERATIONS // 2  # the init, then every 2nd iteration
    assert all("step" in timelines for static, timelines, _ in chunks if not static)
    assert any("humans_iteration" in timelines for static, timelines, _ in chunks)


def test_each_loss_term_is_a_series_on_its_stage_timeline_and_step(recording):
    chunks = read_chunks(recording.written[0])
    expected = {"/losses/humans/collision": ITERATIONS, "/losses/humans/depth": ITERATIONS,
                "/losses/joint/occ_sil": 3}
    for entity, rows in expected.items():
        stage = entity.split("/")[2]
        other = "joint" if stage == "humans" else "humans"
        assert sum(r for _, _, r in chunks[entity]) == rows
        assert all({"step", f"{stage}_iteration"} <= tl for _, tl, _ in chunks[entity])
        assert not any(f"{other}_iteration" in tl for _, tl, _ in chunks[entity])
    assert sum(r for _, _, r in chunks["/stage"]) == 2  # one marker where each stage starts


def test_recording_properties_hold_config_and_run_key(recording):
    store = RrdReader(recording.written[1]).store()
    schema = str(store.schema())
    for column in ("property:recon:config", "property:recon:run_key", "property:recon:scene",
                   "property:recon:method"):
        assert column in schema


def test_metrics_are_logged_and_undefined_ones_skipped(recording):
    chunks = read_chunks(recording.written[0])
    assert "/metrics/E_H-col" in chunks and "/metrics" in chunks
    assert "/metrics/E_HO-depth" not in chunks


def test_nested_start_and_end_close_only_at_the_outermost(tmp_path):
    tracker = RerunTracker(tmp_path)
    camera, image = Camera.default(32, 24), np.zeros((24, 32, 3), np.uint8)
    tracker.start_scene("s", camera, image, {})
    tracker.start_scene("s", camera, image, {"stage_count": 3})  # the pipeline opens it too
    tracker.log_losses("humans", 0, {"collision": 1.0})
    tracker.end_scene()
    assert tracker.written == []
    tracker.log_metrics({"E_H-col": 0.0})
    tracker.end_scene()
    assert tracker.written == [tmp_path / "s.rrd"]
    verify(tracker.written[0])


def test_close_after_a_failure_leaves_a_valid_file(tmp_path):
    tracker = RerunTracker(tmp_path)
    tracker.start_scene("broken", Camera.default(32, 24), np.zeros((24, 32, 3), np.uint8), {})
    tracker.log_losses("objects", 0, {"occ_sil": 1.0})
    tracker.close()
    verify(tmp_path / "broken.rrd")


def test_misuse_is_reported_clearly(tmp_path):
    tracker = RerunTracker(tmp_path)
    with pytest.raises(ReconError, match="start_scene"):
        tracker.log_losses("humans", 0, {"collision": 1.0})
    tracker.start_scene("s", Camera.default(32, 24), np.zeros((24, 32, 3), np.uint8), {})
    with pytest.raises(ReconError, match="needs its faces"):
        tracker.log_mesh("humans/h0", tetrahedron()[0], None)
    with pytest.raises(ReconError, match="labels"):
        tracker.log_masks("camera/masks", [np.zeros((24, 32), bool)], [])
    tracker.close()


def test_make_tracker_follows_the_config(tmp_path):
    assert isinstance(make_tracker(compose_config(["tracker=none"]).tracker, tmp_path),
                      NullTracker)
    tracker = make_tracker(compose_config(["tracker.log_every=5"]).tracker, tmp_path)
    assert isinstance(tracker, RerunTracker) and tracker.log_every == 5
    null = NullTracker()
    null.start_scene("s", Camera.default(), np.zeros((480, 640, 3), np.uint8), {})
    null.log_losses("humans", 0, {"collision": 1.0})
    null.end_scene()
    assert not list(tmp_path.iterdir())


def view_origins(item) -> dict[str, str]:
    """class of view -> origin, for every view under a blueprint container."""
    if hasattr(item, "origin"):
        return {str(item.origin): item.class_identifier}
    found = {}
    for child in item.contents:
        found.update(view_origins(child))
    return found


def test_blueprint_has_a_plot_per_stage_and_a_view_per_subset():
    origins = view_origins(build_blueprint(["humans", "joint"],
                                           ["objects/o1/subset_1"]).root_container)
    assert origins == {"world": "3D", "world/camera": "2D", "losses/humans": "TimeSeries",
                       "losses/joint": "TimeSeries", "objects/o1/subset_1": "2D",
                       "metrics": "TextDocument", "annotations": "TextLog"}
    assert view_origins(build_blueprint().root_container)["losses"] == "TimeSeries"
