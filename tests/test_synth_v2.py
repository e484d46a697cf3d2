"""synth-v2: determinism, reproducibility by name, cameras, the visible-box regressor,
truncation, distractors, off-grid poses, splits, held-out shapes."""

from __future__ import annotations

import filecmp
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from synth_support import assert_close, scene_summary

from recon.data.generate import draw_scene, generate_suite, write_benchmark_scene
from recon.data.synth import KINDS, SYNTH_V2
from recon.inputs.camera_json import read_camera
from recon.inputs.humans_json import read_humans
from recon.objects import load_library
from recon.scene import mask_bbox
from recon.scene_io import read_scene

FOCAL_RANGE = (0.5 * 640 / np.tan(np.deg2rad(37.5)), 0.5 * 640 / np.tan(np.deg2rad(22.5)))


@pytest.fixture(scope="module")
def suite(tmp_path_factory, body_model):
    out = tmp_path_factory.mktemp("v2")
    return generate_suite(out, seed=22, count=len(KINDS), kind=None, model=body_model,
                          library=load_library(), version="v2")


def _files(folder: Path) -> list[Path]:
    return sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())


def test_same_seed_gives_identical_bytes(tmp_path, body_model, suite):
    again = generate_suite(tmp_path, seed=22, count=1, kind=None, model=body_model,
                           library=load_library(), version="v2")[0]
    assert _files(suite[0]) == _files(again)
    for rel in _files(suite[0]):
        assert filecmp.cmp(suite[0] / rel, again / rel, shallow=False), rel


# The suite fixture's four scenes (seed 22, synth-v2's test split's first four), summarised
# when synth-v3 was added: synth-v2 stays reproducible by name (tests/synth_support.py).
V2_REFERENCE = Path(__file__).parent / "data" / "synth_v2_reference.json"


def test_synth_v2_is_unchanged(suite):
    reference = json.loads(V2_REFERENCE.read_text())
    assert [f.name for f in suite] == sorted(reference)
    for folder in suite:
        assert_close(scene_summary(folder), reference[folder.name], folder.name)


def test_scenes_carry_their_camera_and_people(suite):
    focals = []
    for folder in suite:
        gt = read_scene(folder / "gt")
        camera, source = read_camera(folder / "camera.json")
        assert source == "synthetic" and camera == gt.camera
        assert FOCAL_RANGE[0] - 1e-6 <= camera.f <= FOCAL_RANGE[1] + 1e-6
        focals.append(camera.f)
        humans, _ = read_humans(folder / "init" / "humans.json")
        assert {h.id for h in humans} == {i.id for i in gt.humans()}
        assert 1 <= len(humans) <= 6
        assert gt.meta["suite_version"] == "synth-v2"
    assert np.ptp(focals) > 20  # the cameras differ


def test_ground_truth_has_no_interpenetration(suite):
    from eval import metrics

    for folder in suite:
        scores = metrics.score_scene(read_scene(folder / "gt"), col_tol=0.005)
        assert not scores["n_colliding_H"] and not scores["n_colliding_HO"], folder.name


def test_regressor_camera_is_fitted_to_the_visible_box(suite, body_model):
    from recon.bodies import BodyParams

    model = body_model
    for folder in suite:
        gt = read_scene(folder / "gt")
        humans, _ = read_humans(folder / "init" / "humans.json")
        for h in humans:
            inst = next(i for i in gt.instances if i.id == h.id)
            box = mask_bbox(inst.mask)
            assert np.allclose(h.bbox, box)
            phen = torch.tensor([[h.phenotype.get(n, 0.5) for n in model.phenotype_names]])
            pose = model.pose_from_dict({k: torch.tensor(v) for k, v in h.pose.items()})
            with torch.no_grad():
                body = model.articulate(BodyParams(pose=pose, phenotype=phen), proxy=False)
            import roma

            rot = roma.rotvec_to_rotmat(torch.tensor(h.rotation, dtype=torch.float64)).numpy()
            verts = body.vertices[0].numpy().astype(np.float64) @ rot.T
            height = h.camera.sigma * np.ptp(verts[:, 1])
            assert abs(height - (box[3] - box[1])) < 1e-3, (folder.name, h.id)


def test_people_cut_by_the_border_keep_the_cut_box(tmp_path, body_model):
    settings = replace(SYNTH_V2, bystander=1.0, distractor=0.0)
    rendered = draw_scene(3, "hh", body_model, load_library(), settings)
    width = rendered.composed.camera.width
    cut = [k for k, a in enumerate(rendered.composed.actors) if a.kind == "human"
           and rendered.amodal[k].sum() > 0
           and (rendered.visible[k][:, 0].any() or rendered.visible[k][:, -1].any())]
    assert cut, "no person touches the left or right border"
    folder = write_benchmark_scene(rendered, tmp_path / "s", body_model, 3, settings)
    humans, _ = read_humans(folder / "init" / "humans.json")
    for k in cut:
        h = next(h for h in humans if h.id == rendered.composed.actors[k].id)
        assert h.bbox[0] == 0 or h.bbox[2] >= width - 1  # the box ends at the border


def test_distractors_are_drawn_but_ignored(tmp_path, body_model):
    from recon.categories import OBJECT_CATEGORIES
    from recon.config import compose_config
    from recon.pipeline import load_scene_input
    from recon.pipeline_parts import detect

    settings = replace(SYNTH_V2, distractor=1.0, bystander=0.0)
    rendered = draw_scene(4, "ho", body_model, load_library(), settings)
    folder = write_benchmark_scene(rendered, tmp_path / "s", body_model, 4, settings)
    gt = read_scene(folder / "gt")
    distractors = gt.meta["distractors"]
    assert distractors and all(d["category"] not in OBJECT_CATEGORIES for d in distractors)
    assert not any(i.id.startswith("d") for i in gt.instances)
    k = next(k for k, a in enumerate(rendered.composed.actors) if a.meta.get("distractor"))
    mask = rendered.visible[k]
    assert mask.sum() > 0
    detections = detect(load_scene_input(folder), compose_config(["tracker=none"]))
    for d in detections:
        overlap = (d.mask & mask).sum() / max(1, d.mask.sum())
        assert overlap < 0.5, (d.category, overlap)


def test_poses_leave_the_hypothesis_grid():
    from recon.data import object_poses as P

    up = np.array([0.0, -1.0, 0.0])
    assert np.allclose(P.board_on_ground(0.3, "flipped") @ up, -up, atol=1e-9)
    assert abs((P.board_on_ground(0.3, "side") @ up)[1]) < 1e-9
    long_axis = np.array([1.0, 0.0, 0.0])
    assert abs((P.surfboard_carry(0.2, "on_head") @ long_axis)[1]) < 1e-9
    assert abs(abs((P.surfboard_carry(0.2, "upright") @ long_axis)[1]) - 1) < 1e-9
    rng = np.random.default_rng(0)
    forearm = np.array([0.0, 0.2, -0.2])
    dirs = np.array([P.swing_direction(rng, forearm) for _ in range(200)])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    assert np.degrees(np.arccos(np.clip(dirs @ dirs[0], -1, 1))).max() > 120


def test_lean_turns_about_the_ground_contact():
    import trimesh

    from recon.data import object_poses as P
    from recon.data.actors import Actor

    box = trimesh.creation.box((1.6, 1.0, 0.1))
    box.apply_translation([0.0, -0.5, 3.0])  # resting on the ground y = 0, long axis x
    actor = Actor("o0", "object", "bicycle", np.asarray(box.vertices), np.asarray(box.faces),
                  box.copy(), meta={"rotation_level": np.eye(3).tolist(),
                                    "translation": [0.0, 0.0, 0.0]})
    P.lean_group([actor], actor, np.deg2rad(12.0))
    assert abs(actor.vertices[:, 1].max() - 0.05 * np.sin(np.deg2rad(12.0))) < 1e-6
    rot = np.asarray(actor.meta["rotation_level"])
    assert abs(np.degrees(np.arccos((np.trace(rot) - 1) / 2)) - 12.0) < 1e-6


def test_splits_are_distinct_and_named():
    from recon.data.suite import SUITES, resolve_split, suite_root
    from recon.errors import ReconError

    v2 = SUITES["synth-v2"]
    assert SUITES["synth-v3"].splits == v2.splits and SUITES["synth-v3"].version == "v3"
    assert set(v2.splits) == {"tune", "test", "tune-occluded", "test-occluded",
                              "tune-uneven", "test-uneven"}
    assert len({s.seed for s in v2.splits.values()}) == 6
    assert v2.splits["tune"].count + v2.splits["test"].count == 48
    assert v2.splits["test-occluded"].kind == "occluded"
    assert v2.splits["tune-occluded"].kind == "occluded"
    assert v2.splits["test-uneven"].kind == v2.splits["tune-uneven"].kind == "uneven"
    assert v2.splits["tune"].kind is None and v2.splits["test"].kind is None
    assert suite_root("synth-v2", "tune", "/c") != suite_root("synth-v2", "test", "/c")
    assert suite_root("synth-v1", "test", "/c") == Path("/c/suites/synth-v1")
    with pytest.raises(ReconError, match="data.split"):
        resolve_split("synth-v2", "train")
    with pytest.raises(ReconError, match="data.suite"):
        resolve_split("synth-v9", "test")


def test_objects_are_not_library_exemplars(suite):
    """Every ground-truth object is a held-out shape: not a library exemplar by name, and away
    from the best-aligned exemplar (shape distance, Chamfer over the object's size). A shape
    measures <= 0.002 against itself; 3 % of the size is out of reach for real shapes of thin
    categories (a racket or a bat differs from another by millimetres), so the floors are: every
    object above 0.001, the suite's mean above 0.004 (figures: benchmarks/object_families.py)."""
    from recon.data.shape_distance import exemplar_distance
    from recon.objects.exemplar import Exemplar

    library = load_library()
    distances = []
    for folder in suite:
        for inst in read_scene(folder / "gt").objects():
            assert inst.meta["exemplar"] not in library.names, (folder.name, inst.id)
            shape = Exemplar(inst.meta["exemplar"], inst.category,
                             np.asarray(inst.vertices, np.float32), np.asarray(inst.faces),
                             {}, {}, {}, "ground truth")
            distances.append(exemplar_distance(shape, library))
            assert distances[-1] > 0.001, (folder.name, inst.id, distances[-1])
    assert distances and np.mean(distances) > 0.004, distances
