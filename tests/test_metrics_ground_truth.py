"""Ground-truth metrics on hand-made scenes: PCDR, translation, rotation, per-vertex error."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from eval.metrics import score_scene
from eval.metrics.ground_truth import (
    depth_relation,
    kabsch_rotation,
    match_instances,
    rotation_angle_deg,
    surface_centroid,
)
from recon.errors import ReconError
from recon.scene import Camera, Instance, Scene

CAMERA = Camera.default(160, 120)
EXTENTS = [0.3, 0.5, 0.2]  # not symmetric under any rotation but the identity


def box_instance(iid, kind, centre, rotation=None, subdivide=0, meta=None) -> Instance:
    mesh = trimesh.creation.box(extents=EXTENTS)
    for _ in range(subdivide):
        mesh = mesh.subdivide()
    vertices = mesh.vertices if rotation is None else mesh.vertices @ rotation.T
    return Instance(iid, kind, "person" if kind == "human" else "bench",
                    (vertices + centre).astype(np.float32), mesh.faces.astype(np.int64),
                    meta=meta or {})


def depth_scene(depths: dict[str, float]) -> Scene:
    kinds = {"h1": "human", "h2": "human", "h3": "human", "o": "object"}
    return Scene(CAMERA, [box_instance(i, kinds[i], [0.6 * k, 0.0, z])
                          for k, (i, z) in enumerate(depths.items())])


def test_depth_relation_and_same_layer():
    assert depth_relation(3.0, 3.5) == -1
    assert depth_relation(3.5, 3.0) == 1
    assert depth_relation(3.0, 3.19) == 0
    assert depth_relation(3.0, 3.19, same_layer_m=0.1) == -1


def test_pcdr_on_hand_made_relations():
    gt = depth_scene({"h1": 3.0, "h2": 3.5, "h3": 4.0, "o": 3.1})
    pred = depth_scene({"h1": 3.0, "h2": 3.6, "h3": 3.0, "o": 3.15})
    # h1-h2 closer/closer (right), h1-h3 closer/same (wrong), h2-h3 closer/farther (wrong),
    # h1-o same/same (right), h2-o farther/farther (right), h3-o farther/same (wrong).
    m = score_scene(pred, gt=gt)
    assert m["PCDR"] == pytest.approx(50.0)
    assert m["PCDR_H"] == pytest.approx(100 / 3)
    assert m["PCDR_HO"] == pytest.approx(200 / 3)
    assert m["n_matched"] == 4


def test_translation_and_per_vertex_error_of_a_shift():
    gt = Scene(CAMERA, [box_instance("h", "human", [0, 0, 3]),
                        box_instance("o", "object", [0.5, 0, 3])])
    pred = Scene(CAMERA, [box_instance("h", "human", [0.3, 0, 3.4]),
                          box_instance("o", "object", [0.5, 0, 3.1])])
    m = score_scene(pred, gt=gt)
    assert m["trans_err_H_m"] == pytest.approx(0.5, abs=1e-6)
    assert m["trans_err_O_m"] == pytest.approx(0.1, abs=1e-6)
    assert m["trans_err_m"] == pytest.approx(0.3, abs=1e-6)
    assert m["v2v_err_m"] == pytest.approx(0.3, abs=1e-6)
    assert m["rot_err_deg"] == pytest.approx(0.0, abs=1e-3)


def test_rotation_error_of_a_known_rotation():
    r_gt = Rotation.from_rotvec([0.2, -0.4, 0.1]).as_matrix()
    r_rel = Rotation.from_rotvec(np.radians(30) * np.array([1, 2, 3]) / np.sqrt(14)).as_matrix()
    gt = Scene(CAMERA, [box_instance("o", "object", [0, 0, 3], r_gt)])
    pred = Scene(CAMERA, [box_instance("o", "object", [0.1, 0, 3], r_rel @ r_gt)])
    assert score_scene(pred, gt=gt)["rot_err_deg"] == pytest.approx(30.0, abs=1e-3)
    assert rotation_angle_deg(kabsch_rotation(gt.instances[0].vertices,
                                              pred.instances[0].vertices)) == pytest.approx(30.0)


def test_rotation_error_falls_back_to_meta_rotation_then_to_none():
    r_gt = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix()
    r_pred = Rotation.from_rotvec([0.0, 0.3 + np.radians(20), 0.0]).as_matrix()
    gt = Scene(CAMERA, [box_instance("o", "object", [0, 0, 3], r_gt,
                                     meta={"rotation": r_gt.tolist()})])
    pred = Scene(CAMERA, [box_instance("o", "object", [0, 0, 3], r_pred, subdivide=1,
                                       meta={"rotation": r_pred.tolist()})])
    m = score_scene(pred, gt=gt)
    assert m["rot_err_deg"] == pytest.approx(20.0, abs=1e-6)
    assert m["v2v_err_m"] is None  # vertex counts differ
    assert m["trans_err_O_m"] == pytest.approx(0.0, abs=1e-6)
    pred.instances[0].meta = {}
    assert score_scene(pred, gt=gt)["rot_err_deg"] is None
    pred.instances[0].meta = {"rotation": [[1, 0], [0, 1]]}
    with pytest.raises(ReconError, match="meta.rotation"):
        score_scene(pred, gt=gt)


def test_matching_falls_back_to_mask_iou():
    gt = Scene(CAMERA, [box_instance("gt_a", "human", [-0.5, 0, 3]),
                        box_instance("gt_b", "human", [0.5, 0, 3])])
    pred = Scene(CAMERA, [box_instance("p1", "human", [0.5, 0, 3.2]),
                          box_instance("p2", "human", [-0.5, 0, 3.1])])
    left = np.zeros((CAMERA.height, CAMERA.width), bool)
    left[:, :80] = True
    for scene, ids in ((gt, (0, 1)), (pred, (1, 0))):
        scene.instances[ids[0]].mask, scene.instances[ids[1]].mask = left, ~left
    pairs = {(m.pred.id, m.gt.id) for m in match_instances(pred, gt)}
    assert pairs == {("p1", "gt_b"), ("p2", "gt_a")}
    m = score_scene(pred, gt=gt)
    assert m["trans_err_m"] == pytest.approx(0.15, abs=1e-6)


def test_surface_centroid_ignores_mesh_density():
    mesh = trimesh.creation.box(extents=EXTENTS)
    # Densify one face only: the vertex mean moves, the surface centroid does not.
    faces = np.asarray(mesh.faces)
    dense_v, dense_f = trimesh.remesh.subdivide(mesh.vertices, faces[:2])
    for _ in range(3):
        dense_v, dense_f = trimesh.remesh.subdivide(dense_v, dense_f)
    vertices = np.concatenate([mesh.vertices, dense_v])
    all_faces = np.concatenate([faces[2:], dense_f + len(mesh.vertices)])
    assert np.allclose(surface_centroid(vertices, all_faces), 0.0, atol=1e-9)
    assert np.abs(vertices.mean(axis=0)).max() > 0.05


def _box_with_bump(rotation: np.ndarray, centre) -> Instance:
    """A box with a small box on its +x face: the same shape after a half-turn about x, not
    about y or z."""
    body = trimesh.creation.box(extents=EXTENTS)
    bump = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    bump.apply_translation([0.2, 0.0, 0.0])
    mesh = trimesh.util.concatenate([body, bump])
    v = mesh.vertices @ rotation.T + centre
    return Instance("o", "object", "bench", v.astype(np.float32), mesh.faces.astype(np.int64))


def test_symmetric_rotation_error_forgives_only_the_shapes_own_half_turns():
    from eval.metrics.ground_truth import self_symmetries

    r_gt = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    gt = Scene(CAMERA, [_box_with_bump(r_gt, [0, 0, 3])])
    assert len(self_symmetries(gt.instances[0].vertices)) == 2  # identity, half-turn about x
    for axis, sym in (([1, 0, 0], 0.0), ([0, 1, 0], 180.0), ([0, 0, 1], 180.0)):
        turn = Rotation.from_rotvec(np.pi * np.array(axis, float)).as_matrix()
        pred = Scene(CAMERA, [_box_with_bump(r_gt @ turn, [0.05, 0, 3])])
        m = score_scene(pred, gt=gt)
        assert m["rot_err_deg"] == pytest.approx(180.0, abs=1e-3)
        assert m["rot_err_sym_deg"] == pytest.approx(sym, abs=1e-3), axis
    small = Rotation.from_rotvec([0.0, np.radians(25), 0.0]).as_matrix()
    m = score_scene(Scene(CAMERA, [_box_with_bump(r_gt @ small, [0, 0, 3])]), gt=gt)
    assert m["rot_err_deg"] == pytest.approx(25.0, abs=1e-3)
    assert m["rot_err_sym_deg"] == pytest.approx(25.0, abs=1e-3)
    # a plain box is its own image under all three half-turns
    assert len(self_symmetries(box_instance("b", "object", [0, 0, 3]).vertices)) == 4


def test_surface_error_of_concentric_spheres():
    import trimesh

    from eval.metrics.ground_truth import surface_error
    from recon.scene import Instance

    def sphere(radius):
        m = trimesh.creation.icosphere(subdivisions=4, radius=radius)
        return Instance("o0", "object", "bat", np.asarray(m.vertices, np.float32),
                        np.asarray(m.faces))

    assert surface_error(sphere(1.0), sphere(1.0)) < 1e-6
    assert abs(surface_error(sphere(1.0), sphere(1.1)) - 0.1) < 3e-3


def test_an_object_0_6_m_off_is_a_catastrophe_at_2_m_but_not_at_4_m():
    from eval.metrics.catastrophes import is_catastrophe

    assert is_catastrophe("object", 0.6, 2.0)  # 0.6 > 25 % of 2 m
    assert not is_catastrophe("object", 0.6, 4.0)  # 0.6 < 1 m and < 25 % of 4 m
    assert is_catastrophe("object", 1.01, 8.0)  # more than 1 m at any depth
    assert is_catastrophe("human", 0.51, 9.0) and not is_catastrophe("human", 0.49, 1.0)


def test_catastrophes_relative_depth_and_per_category_of_a_known_scene():
    # Objects: a bench 0.6 m off in depth at 2 m (catastrophe by the 25 % rule), a bench
    # 0.6 m off in depth at 4 m (not), a bicycle 0.2 m off sideways at 3 m; one person
    # 0.6 m off in depth at 3 m (catastrophe), one exact.
    gt = Scene(CAMERA, [box_instance("o1", "object", [0.0, 0.0, 2.0]),
                        box_instance("o2", "object", [1.0, 0.0, 4.0]),
                        box_instance("o3", "object", [-1.0, 0.0, 3.0]),
                        box_instance("h1", "human", [0.5, 0.5, 3.0]),
                        box_instance("h2", "human", [-0.5, 0.5, 5.0])])
    gt.get("o3").category = "bicycle"
    pred = Scene(CAMERA, [box_instance("o1", "object", [0.0, 0.0, 2.6]),
                          box_instance("o2", "object", [1.0, 0.0, 4.6]),
                          box_instance("o3", "object", [-0.8, 0.0, 3.0]),
                          box_instance("h1", "human", [0.5, 0.5, 3.6]),
                          box_instance("h2", "human", [-0.5, 0.5, 5.0])])
    m = score_scene(pred, gt=gt)
    assert m["n_matched_O"] == 3 and m["n_catastrophes_O"] == 1
    assert m["catastrophe_rate_O"] == pytest.approx(100 / 3)
    assert m["n_matched_H"] == 2 and m["n_catastrophes_H"] == 1
    assert m["catastrophe_rate_H"] == pytest.approx(50.0)
    assert m["depth_rel_err_O"] == pytest.approx(100 * (0.6 / 2 + 0.6 / 4 + 0) / 3)
    assert m["depth_rel_err_H"] == pytest.approx(100 * (0.6 / 3 + 0) / 2)
    assert m["trans_err_O_m[bench]"] == pytest.approx(0.6, abs=1e-6)
    assert m["trans_err_O_m[bicycle]"] == pytest.approx(0.2, abs=1e-6)
    assert m["n_catastrophes_O[bench]"] == 1 and m["n_matched_O[bench]"] == 2
    assert m["catastrophe_rate_O[bicycle]"] == 0.0
    assert m["depth_rel_err_O[bench]"] == pytest.approx(100 * (0.3 + 0.15) / 2)
    assert "trans_err_O_m[laptop]" not in m  # only the categories the scene holds


def test_a_scene_without_objects_has_no_object_rates():
    gt = Scene(CAMERA, [box_instance("h1", "human", [0.0, 0.0, 3.0])])
    m = score_scene(Scene(CAMERA, [box_instance("h1", "human", [0.0, 0.0, 3.2])]), gt=gt)
    assert m["catastrophe_rate_O"] is None and m["depth_rel_err_O"] is None
    assert m["n_matched_O"] == 0 and m["catastrophe_rate_H"] == 0.0
