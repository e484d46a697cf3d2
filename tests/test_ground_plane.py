"""Ours' ground plane on known geometry: a plane through known feet among outliers comes
back within 1 cm and 0.5 degrees; the ray factor puts a point on the plane; a rider's feet
off the plane are not counted; standing people with wrong depths land on the plane nearer
their true depths, the rider stays."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
import torch

from recon.extras.ground_plane import (
    Plane,
    fit_ground_plane,
    log_residuals,
    plane_contact_loss,
    plane_normal,
    weighted_median,
)

PITCH, ROLL, HEIGHT = 11.0, -3.0, 1.6
FEET_XZ = [(-1.5, 4.0), (0.5, 5.0), (1.2, 7.0), (-0.3, 9.0), (2.0, 6.0), (-2.0, 5.5)]


def _normal(pitch_deg: float = PITCH, roll_deg: float = ROLL) -> torch.Tensor:
    return plane_normal(torch.tensor(math.radians(pitch_deg), dtype=torch.float64),
                        torch.tensor(math.radians(roll_deg), dtype=torch.float64))


def _on_plane(xz, normal=None, height=HEIGHT, lift=0.0) -> torch.Tensor:
    """(N, 3) points at camera x, z whose y puts them ``lift`` m above the plane."""
    n = _normal() if normal is None else normal
    pts = []
    for x, z in xz:
        y = (lift - height - n[0] * x - n[2] * z) / n[1]
        pts.append([x, float(y), z])
    return torch.tensor(pts, dtype=torch.float64)


def _angle_deg(a: torch.Tensor, b: torch.Tensor) -> float:
    return math.degrees(math.acos(min(1.0, float(a.double() @ b.double()))))


def test_weighted_median_is_the_half_weight_value():
    v = torch.tensor([3.0, 1.0, 2.0, 10.0])
    assert float(weighted_median(v, torch.ones(4))) == 2.0
    assert float(weighted_median(v, torch.tensor([1.0, 1.0, 1.0, 5.0]))) == 10.0


def test_plane_through_known_feet_with_outliers():
    feet = _on_plane(FEET_XZ)
    # a rider's feet 0.35 m up, a jumper 0.6 m up, a person on a step 0.5 m up (at 6 %
    # depth uncertainty a 0.3 m step 6.4 m away is within 3.5 sigma: residuals alone cannot
    # tell it, which is why candidates need pose evidence too)
    outliers = _on_plane([(0.3, 5.0), (1.0, 7.5), (-1.0, 6.5)], lift=0.0)
    outliers = outliers + _normal()[None] * torch.tensor([[0.35], [0.6], [0.5]],
                                                         dtype=torch.float64)
    pts = torch.cat([feet, outliers])
    fit = fit_ground_plane(pts, torch.full((len(pts),), 0.06, dtype=torch.float64),
                           tilt_sigma_deg=(20.0, 20.0))
    assert abs(fit.plane.height - HEIGHT) < 0.01, fit.plane.height
    assert _angle_deg(fit.plane.normal, _normal()) < 0.5
    pitch, roll = fit.plane.pitch_roll
    assert abs(pitch - PITCH) < 0.5 and abs(roll - ROLL) < 0.5, (pitch, roll)
    assert fit.inliers.tolist() == [True] * len(feet) + [False] * 3
    assert float(fit.plane.heights(feet).abs().max()) < 0.01


def test_up_directions_fix_the_tilt_a_row_of_feet_leaves_open():
    # every foot at the same depth: the pitch about that row is not in the points
    row = _on_plane([(-2.0, 6.0), (-0.7, 6.0), (0.6, 6.0), (1.9, 6.0)])
    sigma = torch.full((4,), 0.06, dtype=torch.float64)
    ups = _normal().expand(4, 3)
    fit = fit_ground_plane(row, sigma, ups, up_sigma_deg=5.0, tilt_sigma_deg=(20.0, 20.0))
    assert _angle_deg(fit.plane.normal, _normal()) < 0.5
    # the tilt prior (20 deg) against four ups (5 deg) keeps 1.5 % of the pitch: 0.17 deg,
    # 1.7 cm of height at 6 m
    assert abs(fit.plane.height - HEIGHT) < 0.02


def test_ray_factor_puts_a_point_on_the_plane():
    plane = Plane(_normal(), HEIGHT)
    x = _on_plane([(0.7, 5.0)])
    for k in (0.8, 1.25):
        assert float(plane.ray_factors(x * k)[0]) == pytest.approx(1 / k, rel=1e-9)
        assert float(plane.heights(plane.ray_factors(x * k)[:, None] * x * k)[0]) == \
            pytest.approx(0.0, abs=1e-9)
    above = torch.tensor([[0.0, -3.0, 5.0]], dtype=torch.float64)  # above the horizon
    assert math.isinf(float(plane.ray_factors(above)[0]))
    assert math.isinf(float(log_residuals(above, _normal(), torch.tensor(0.0))[0]))


def test_plane_contact_loss_is_the_log_depth_change_squared():
    plane = Plane(_normal(), HEIGHT)
    x = _on_plane([(0.7, 5.0), (-1.0, 7.0)]).requires_grad_(True)
    sigma = torch.tensor([0.1, 0.2], dtype=torch.float64)
    loss = plane_contact_loss(x * torch.tensor([[1.1], [1.0]], dtype=torch.float64), plane,
                              sigma)
    assert float(loss) == pytest.approx((math.log(1 / 1.1) / 0.1) ** 2, rel=1e-9)
    assert torch.autograd.gradcheck(lambda p: plane_contact_loss(p, plane, sigma),
                                    (x.detach().clone().requires_grad_(True) * 1.05,))


def test_a_fit_without_points_is_refused():
    from recon.errors import ReconError

    with pytest.raises(ReconError, match="no support points"):
        fit_ground_plane(torch.zeros(0, 3), torch.zeros(0))
    with pytest.raises(ReconError, match="sigma"):
        fit_ground_plane(torch.ones(1, 3), torch.zeros(1))


# ---------------------------------------------------------------- people on the plane


def _person(model, pose_name: str, x: float, z_level: float, k: float, name: str, camera):
    """A person of ``pose_name`` whose soles stand on the plane at level-frame (x, z_level),
    then slid along its viewing rays by k (a depth error); its mask rendered."""
    import roma

    from recon.bodies import BodyParams
    from recon.bodies.poses import pose_preset
    from recon.optimize.state import Person
    from recon.render import render_meshes

    pose = model.pose_from_dict({b: torch.tensor(v, dtype=torch.float32)
                                 for b, v in pose_preset(pose_name).items()})
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=pose))
    proxy = body.proxy_vertices[0]
    feet = torch.cat([model.proxy_part_vertices[n] for n in ("left_foot", "right_foot")])
    sole = proxy[feet[proxy[feet, 1].argmax()]]
    R0 = roma.rotvec_to_rotmat(torch.tensor([math.radians(PITCH), 0.0, 0.0]))
    ground = R0 @ torch.tensor([x, HEIGHT, z_level])
    p = Person(id=name, body_full=body.vertices[0], body_proxy=proxy, faces=model.faces,
               proxy_faces=model.proxy_faces, R0=R0, t0=ground - R0 @ sole, mask=None,
               part_ids=dict(model.proxy_part_vertices))
    with torch.no_grad():
        p.mask = render_meshes([p.world("full")], [p.faces], camera,
                               with_depth=False).coverage[0].numpy()
    p.log_s = torch.tensor(math.log(k))
    return p


def test_standing_people_land_on_the_plane_and_the_rider_stays(body_model):
    from recon.extras.ground_support import GroundSettings, place_on_ground
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    errors = {"h0": 1.08, "h1": 0.94, "h2": 0.93, "h3": 1.05}
    spots = {"h0": (-1.2, 5.0), "h1": (0.4, 6.0), "h2": (1.5, 7.5), "h3": (-0.2, 8.5)}
    people = [_person(body_model, "standing", *spots[i], k, i, camera) for i, k in errors.items()]
    rider = _person(body_model, "riding", 0.9, 5.5, 1.0, "rider", camera)
    rider.t0 = rider.t0 - torch.tensor(_normal().tolist(), dtype=torch.float32) * 0.35
    st = GroundSettings(people_sigma=0.06, object_sigma=0.2, gate=3.0)
    before = {p.id: abs(math.log(float(p.log_s.exp()))) for p in people}
    rec = place_on_ground(people + [rider], [], camera, st, supported=set())
    assert rec.plane is not None
    assert abs(rec.plane.height - HEIGHT) < 0.08, rec.plane.height  # 5 %, from four people
    assert "not standing" in rec.decisions["rider"] and "rider" not in rec.moved
    after = {p.id: abs(float(p.log_s)) for p in people}
    assert set(rec.moved) == set(errors)
    # the depth errors (+8, -6, -7, +5 %) partly average out on the shared plane: four
    # points and three unknowns leave the plane about as uncertain as each person at its
    # ray, so each moves about half way (0.26 -> 0.15 in sum |log k| here)
    assert sum(after.values()) < 0.65 * sum(before.values()), (before, after)
    assert float(rider.log_s) == 0.0


def test_a_plane_on_fewer_people_than_min_people_moves_nobody(body_model):
    from recon.extras.ground_support import GroundSettings, place_on_ground
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    spots = {"h0": (-1.2, 5.0, 1.08), "h1": (0.4, 6.0, 0.94)}

    def pair():
        return [_person(body_model, "standing", x, z, k, i, camera)
                for i, (x, z, k) in spots.items()]

    moved = place_on_ground(pair(), [], camera, GroundSettings(0.06, 0.2, 3.0), set())
    assert set(moved.moved) == {"h0", "h1"}  # min_people 1: both slide
    two = pair()
    rec = place_on_ground(two, [], camera, GroundSettings(0.06, 0.2, 3.0, min_people=3), set())
    assert rec.plane is not None and not rec.moved and not rec.supports
    assert [round(float(p.log_s.exp()), 6) for p in two] == [1.08, 0.94]
    assert all("2 people on the plane, fewer than min_people 3" in rec.decisions[i]
               for i in spots), rec.decisions


def test_ours_joint_stage_places_people_on_the_plane_and_records_it(body_model):
    import dataclasses

    from recon.config import compose_config
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_people, stage_settings
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    errors = {"h0": 1.08, "h1": 0.94, "h2": 0.93}
    spots = {"h0": (-1.2, 5.0), "h1": (0.4, 6.0), "h2": (1.5, 7.5)}
    people = [_person(body_model, "standing", *spots[i], k, i, camera) for i, k in errors.items()]
    settings = dataclasses.replace(stage_settings(compose_config(
        ["tracker=none", "method.extras.ground_plane.enabled=true"])).joint, iterations=1)
    assert settings.ground is not None and "ground" in settings.loss.terms
    record = optimise_joint(people, [], grids_for_people(people, None), [], camera, settings)
    meta = record.meta["ground_plane"]
    assert set(meta["moved"]) == set(errors)
    assert all("standing; on the plane" in meta["decisions"][i] for i in errors)
    assert abs(meta["height"] - HEIGHT) < 0.1 and len(meta["supports"]) == 3
    assert "ground" in record.history


def test_the_recording_shows_the_plane_and_the_decisions():
    from recon.track.extras_log import log_contacts, log_ground_plane

    class Tracker:
        def __init__(self):
            self.meshes, self.texts = {}, {}

        def log_static_mesh(self, path, vertices, faces, colour=None):
            self.meshes[path] = (vertices, faces)

        def log_text(self, path, text, static=False):
            self.texts[path] = text

    t = Tracker()
    meta = {"normal": _normal().tolist(), "height": HEIGHT, "pitch_roll": [PITCH, ROLL],
            "supports": _on_plane([(0.0, 5.0)]).tolist(), "decisions": {"h0": "standing"},
            "moved": {"h0": 1.02}}
    log_ground_plane(t, "joint", meta)
    v, f = t.meshes["stages/joint/ground_plane"]
    plane = Plane(_normal(), HEIGHT)
    assert float(plane.heights(torch.as_tensor(v)).abs().max()) < 1e-9
    a, b, c = (torch.as_tensor(v[i]) for i in f[0])
    assert float(torch.linalg.cross(b - a, c - a) @ _normal()) > 0  # faces up
    assert "pitch 11.0 deg" in t.texts["stages/joint/ground_plane/decisions"]
    log_contacts(t, "joint", [["h0", "o1", "right_palm", "handle", 0.9]])
    assert "h0 right_palm - o1 handle" in t.texts["stages/joint/contacts"]


def test_ground_first_slides_regressed_people_towards_their_true_depth(body_model):
    """Four standing people whose regressor got each one's size and depth wrong by the same
    factor (a body regressed to the mean height: +8, -6, -7, +5 %, its projection right):
    ours' ground_first, before any stage, fits the plane to those regressed soles and slides
    every one of them back along its rays, about half of the way (four points and three
    unknowns leave the plane about as uncertain as each person at its ray: 0.26 -> 0.15 in
    sum |log depth error|); the record says so."""
    from recon.config import compose_config
    from recon.pipeline_parts import ground_first, stage_settings
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    errors = {"h0": 1.08, "h1": 0.94, "h2": 0.93, "h3": 1.05}
    spots = {"h0": (-1.2, 5.0), "h1": (0.4, 6.0), "h2": (1.5, 7.5), "h3": (-0.2, 8.5)}
    people = []
    for i, k in errors.items():
        p = _person(body_model, "standing", *spots[i], 1.0, i, camera)
        # the regressor's output: the body and its translation scaled by k about the camera
        people.append(dataclasses.replace(p, body_full=k * p.body_full,
                                          body_proxy=k * p.body_proxy, t0=k * p.t0))
    settings = stage_settings(compose_config(
        ["tracker=none", "method.extras.ground_first.enabled=true"]))
    assert settings.ground_first is not None and not settings.ground_first.objects
    assert stage_settings(compose_config(
        ["tracker=none", "ablation=no_ground_first"])).ground_first is None
    record = ground_first(people, [], camera, settings)
    meta = record.meta["ground_plane"]
    assert record.name == "ground" and set(meta["moved"]) == set(errors)
    before = sum(abs(math.log(k)) for k in errors.values())
    # the depth each person ends at, relative to the true one: k * s
    after = sum(abs(math.log(errors[p.id]) + float(p.log_s)) for p in people)
    assert after < 0.65 * before, (before, after)
    assert abs(meta["height"] - HEIGHT) < 0.08
    # the later stages' person-scale prior holds each person where the plane put it
    assert all(p.scale_ref == pytest.approx(math.exp(float(p.log_s))) for p in people)
    assert any(p.scale_ref != 1.0 for p in people)


def test_ground_first_from_the_cache_leaves_people_as_fitting_does(body_model, tmp_path):
    """A sweep's second job takes the plane from the disk cache: every person's scale and
    scale_ref, and the record's plane and moves, are what the fit gave, bit for bit."""
    from recon.cache import DiskCache
    from recon.config import compose_config
    from recon.pipeline_parts import ground_first, stage_settings
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    spots = {"h0": (-1.2, 5.0, 1.08), "h1": (0.4, 6.0, 0.94), "h2": (1.5, 7.5, 0.93)}

    def people():
        out = []
        for i, (x, z, k) in spots.items():
            p = _person(body_model, "standing", x, z, 1.0, i, camera)
            out.append(dataclasses.replace(p, body_full=k * p.body_full,
                                           body_proxy=k * p.body_proxy, t0=k * p.t0))
        return out

    settings = stage_settings(compose_config(
        ["tracker=none", "method.extras.ground_first.enabled=true"]))
    cache = DiskCache(tmp_path)
    fitted, served = people(), people()
    first = ground_first(fitted, [], camera, settings, cache)
    second = ground_first(served, [], camera, settings, cache)
    assert (cache.misses, cache.hits) == (1, 1) and second.meta["cached"] is True
    assert second.meta["ground_plane"] == json.loads(json.dumps(first.meta["ground_plane"]))
    assert set(first.meta["ground_plane"]["moved"]) == set(spots)
    for a, b in zip(fitted, served, strict=True):
        assert torch.equal(a.log_s, b.log_s) and a.scale_ref == b.scale_ref != 1.0


def _board_on_plane(camera, x: float, z_level: float, k: float):
    """A street skateboard lying on the plane at level-frame (x, z_level), then slid along its
    viewing rays by k (a depth error); its target mask rendered."""
    import numpy as np
    import roma

    from recon.objects import load_library
    from recon.optimize.state import ObjectFit, Placed
    from recon.render import render_meshes

    ex = load_library().get("skateboard/street")
    v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32)
    faces = torch.tensor(np.asarray(ex.faces), dtype=torch.int64)
    R = roma.rotvec_to_rotmat(torch.tensor([math.radians(PITCH), 0.0, 0.0]))
    low = v[v[:, 1].argmax()]  # the exemplar's y points down, as the camera's
    t = R @ (torch.tensor([x, HEIGHT, z_level]) - low)
    pose = Placed.from_translation(R, k * t, torch.tensor(math.log(k)),
                                   (camera.f, camera.cx, camera.cy))
    with torch.no_grad():
        mask = render_meshes([pose.apply(v)], [faces], camera,
                             with_depth=False).coverage[0].numpy()
    return ObjectFit(id="o0", category="skateboard", exemplar=ex.name, vertices=v, faces=faces,
                     part_ids={n: torch.tensor(np.asarray(i)) for n, i in ex.parts.items()},
                     contacts=dict(ex.contacts), scale_mean=1.0, scale_std=0.15, pose=pose,
                     target=mask, eta=~mask, visible_mask=mask,
                     extent=float(np.ptp(np.asarray(ex.vertices), axis=0).max()))


def test_a_resting_board_slides_onto_the_peoples_plane_without_moving_it(body_model):
    """ground_first's objects: four people where they stand and a skateboard lying 30 % too
    far; placed on the people's plane (not fitted with it), the plane is the people's own and
    the board comes back most of the way (its share under sigma 0.2 against the plane's)."""
    from recon.extras.ground_support import GroundSettings, place_on_ground
    from recon.scene import Camera

    camera = Camera.default(640, 480)
    spots = {"h0": (-1.2, 5.0), "h1": (0.4, 6.0), "h2": (1.5, 7.5), "h3": (-0.2, 8.5)}

    def people():
        return [_person(body_model, "standing", *spots[i], 1.0, i, camera) for i in spots]

    alone = place_on_ground(people(), [], camera,
                            GroundSettings(0.06, 0.2, 3.0, objects=False), set())
    board = _board_on_plane(camera, 0.5, 5.5, 1.3)
    st = GroundSettings(0.06, 0.2, 3.0, objects=True, objects_in_fit=False)
    rec = place_on_ground(people(), [board], camera, st, set())
    assert rec.plane.height == pytest.approx(alone.plane.height, rel=1e-6)
    assert torch.allclose(rec.plane.normal, alone.plane.normal, atol=1e-6)
    assert "resting" in rec.decisions["o0"] and "on the plane" in rec.decisions["o0"]
    left = math.log(1.3) + math.log(rec.moved["o0"])  # the board's remaining log depth error
    assert abs(left) < 0.3 * math.log(1.3), rec.moved["o0"]
