"""PHOSA's stages on known answers: its rotation parametrisation, the box translation, its
pose search fits a rendered mask, the per-pair class weights, and its joint stage fixes a
human-human depth order by the people's scales alone."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import roma
import torch

from recon.objects import load_library
from recon.optimize.phosa import depth_pair_weights, optimise_phosa
from recon.optimize.pose_search import (
    box_translation,
    matrix_to_rot6d,
    pose_search,
    random_rotations,
    rot6d_to_matrix,
)
from recon.optimize.state import Person
from recon.render import project, render_meshes, scene_visibility
from recon.scene import Camera

CAM = Camera.default(640, 480)


@functools.cache
def _phosa():
    from recon.config import compose_config
    from recon.pipeline_parts import stage_settings

    return stage_settings(compose_config(["method=phosa", "tracker=none"]))


def test_random_rotations_are_rotations_and_round_trip_through_6d():
    R = random_rotations(4000, seed=3, dtype=torch.float64)
    eye = torch.eye(3, dtype=torch.float64).expand(len(R), 3, 3)
    assert torch.allclose(R @ R.transpose(1, 2), eye, atol=1e-9)
    assert torch.allclose(torch.linalg.det(R), torch.ones(len(R), dtype=torch.float64))
    assert float(R.mean(0).abs().max()) < 0.05  # uniform on SO(3): E[R] = 0
    assert torch.allclose(rot6d_to_matrix(matrix_to_rot6d(R)), R, atol=1e-9)


def test_box_translation_matches_the_mask_box_diagonal_and_centre():
    ex = load_library().get("bench/park")
    v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32)
    R = random_rotations(5, seed=1)
    rotated = torch.einsum("bij,vj->bvi", R, v)
    box = (200.0, 150.0, 360.0, 270.0)
    t = box_translation(rotated, box, CAM)
    for k in range(len(R)):
        uv = project(rotated[k] + t[k], CAM, 0.01)[:, :2]
        lo, hi = uv.amin(0), uv.amax(0)
        centre = (lo + hi) / 2
        assert abs(float(centre[0]) - 279.5) < 2 and abs(float(centre[1]) - 209.5) < 2
        w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
        assert (w * w + h * h) ** 0.5 == pytest.approx(200.0, rel=0.02)  # the diagonal
        assert max(w / 160, h / 120) >= 0.99  # the box fits inside or spans it


def test_pose_search_fits_a_rendered_mask():
    torch.manual_seed(0)
    ex = load_library().get("bench/park")
    R = roma.rotvec_to_rotmat(torch.tensor([0.1, 0.8, 0.0]))
    world = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32) @ R.T
    world = world + torch.tensor([0.2, 0.5, 5.0])
    faces = torch.tensor(np.asarray(ex.faces))
    with torch.no_grad():
        mask = render_meshes([world], faces, CAM, with_depth=False).coverage[0].numpy()
    settings = dataclasses.replace(_phosa().objects.search, hypotheses=480, batch=120,
                                   iterations=25, lr=0.01)
    v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32)
    result = pose_search(v, faces, mask, np.ones_like(mask), mask, CAM, settings)
    with torch.no_grad():
        fit = v @ result.rotation.T + result.translation
        sil = render_meshes([fit], faces, CAM, with_depth=False).coverage[0].numpy()
    iou = (sil & mask).sum() / (sil | mask).sum()
    # 480 random rotations, not 2000: a coarse but right fit (0.50-0.60 here with the
    # library's exemplars; with 240 the best hypothesis lands near 0.5, which differs between
    # CPUs)
    assert iou > 0.45, iou


def test_depth_pairs_take_the_object_rows_and_the_person_row():
    rows = [{"depth": 1.0}, {"depth": 1.0}, {"depth": 0.01}, {"depth": 0.1}]
    w = depth_pair_weights(["human", "human", "object", "object"], rows).numpy()
    assert w[0, 1] == w[1, 0] == 1.0  # person row
    assert w[0, 2] == w[2, 1] == pytest.approx(0.01)  # bat's row
    assert w[1, 3] == pytest.approx(0.1)  # bench's row
    assert w[2, 3] == w[3, 2] == pytest.approx(0.055)  # two objects: the mean


def test_joint_stage_fixes_a_human_human_order_by_scale(body_model):
    """Two people overlapping in the image; the masks say the back one is in front. PHOSA's
    ordinal depth covers people too, so their intrinsic scales swap the order; their image
    positions stay (scaling about the camera centre)."""
    from recon.bodies import BodyParams

    with torch.no_grad():
        body = body_model.articulate(BodyParams(pose=body_model.pose_from_dict({})))

    def person(k: int, x: float, z: float) -> Person:
        return Person(id=f"h{k}", body_full=body.vertices[0], body_proxy=body.proxy_vertices[0],
                      faces=body_model.faces, proxy_faces=body_model.proxy_faces,
                      R0=torch.eye(3), t0=torch.tensor([x, 0.2, z]), mask=None,
                      part_ids=dict(body_model.proxy_part_vertices))

    observed = [person(0, -0.15, 4.0), person(1, 0.15, 3.8)]  # h1 in front
    with torch.no_grad():
        vis = scene_visibility(render_meshes([p.world("full") for p in observed],
                                             [body_model.faces] * 2, CAM)).instance.numpy()
    people = [person(0, -0.15, 4.0), person(1, 0.15, 4.2)]  # placed with h1 behind
    for k, p in enumerate(people):
        p.mask = vis == k
    with torch.no_grad():
        before = [project(p.world("full"), CAM, 0.01)[:, :2] for p in people]
    settings = dataclasses.replace(_phosa().joint, iterations=200)
    record = optimise_phosa(people, [], CAM, settings)
    assert record.history["depth"][-1] < 0.2 * record.history["depth"][0]
    with torch.no_grad():
        z = [float(p.world("full")[:, 2].mean()) for p in people]
        assert z[1] < z[0], z
        for p, uv in zip(people, before, strict=True):
            assert torch.allclose(project(p.world("full"), CAM, 0.01)[:, :2], uv, atol=1e-2)


def test_joint_stage_terms_carry_the_class_weights():
    """One laptop at 1.3 x its prior size: the first recorded scale term is PHOSA's laptop
    weight x (s - mean)^2 in PHOSA's units (half the size in metres; 1 at the default extent
    of 2 m) and the silhouette term its sil weight x the kept-pixel ratio."""
    import math

    from recon.optimize.common import resample_mask, square_crop
    from recon.optimize.state import ObjectFit, Placed
    from recon.scene import mask_bbox

    ex = load_library().get("laptop/13in")
    v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32)
    faces = torch.tensor(np.asarray(ex.faces), dtype=torch.int64)
    pose = Placed.from_translation(roma.rotvec_to_rotmat(torch.tensor([0.6, 0.3, 0.0])),
                                   torch.tensor([0.1, 0.2, 3.0]), torch.tensor(math.log(1.3)),
                                   (CAM.f, CAM.cx, CAM.cy))
    with torch.no_grad():
        mask = render_meshes([pose.apply(v)], faces, CAM, with_depth=False).coverage[0].numpy()
    shifted = np.roll(mask, 6, axis=1)  # the observed mask a little to the right
    obj = ObjectFit(id="o0", category="laptop", exemplar=ex.name, vertices=v, faces=faces,
                    part_ids={}, contacts={}, scale_mean=1.0, scale_std=0.1, pose=pose,
                    target=shifted, eta=np.ones_like(mask), visible_mask=shifted)
    settings = dataclasses.replace(_phosa().joint, iterations=1)
    row = settings.loss.rows["laptop"]
    crop = square_crop([mask_bbox(shifted)], 0.3, CAM, settings.loss.silhouette_resolution)
    target = torch.as_tensor(resample_mask(shifted, crop, CAM), dtype=torch.float32)
    with torch.no_grad():
        sil = render_meshes([pose.apply(v)], faces, crop, with_depth=False).silhouette[0]
    keep, ref = (target >= 0).numpy(), (target > 0).numpy()
    ratio = float(((keep * sil.numpy() - ref) ** 2).sum() / keep.sum())
    record = optimise_phosa([], [obj], CAM, settings)
    assert record.history["scale"][0] == pytest.approx(row["scale"] * 0.3 ** 2, rel=1e-5)
    assert record.history["sil"][0] == pytest.approx(row["sil"] * ratio, rel=1e-5)
    assert row["scale"] == 1e3 and row["sil"] == 10
