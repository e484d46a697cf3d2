"""Shaded renderer and scene views: Lambert values on known geometry, buffers that match the
picture and the differentiable renderer, colours, background, and fitted view cameras."""

import numpy as np
import pytest
import torch
import trimesh

from recon.errors import ReconError
from recon.render import fit_view, render_meshes, scene_views, shade
from recon.render.views import SIDE, TOP
from recon.scene import Camera, Instance, Scene

CAMERA = Camera(f=60.0, cx=31.5, cy=23.5, width=64, height=48)
PLATE_FACES = np.array([[0, 1, 2], [0, 2, 3]])


def _plate(z=2.0, half=0.4):
    return np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]],
                    dtype=np.float32)


def _box(extents, offset):
    box = trimesh.creation.box(extents)
    return (box.vertices + offset).astype(np.float32), np.asarray(box.faces)


def test_plate_facing_the_camera_has_the_lambert_value():
    light = np.array([0.3, -0.5, -1.0])
    ambient = 0.25
    out = shade([_plate()], [PLATE_FACES], CAMERA, [(200, 100, 50)], light_dir=light,
                ambient=ambient, background_colour=(0, 0, 0), return_ids=True)
    # Normal towards the camera: (0, 0, -1).
    intensity = ambient + (1 - ambient) * max(0.0, -light[2] / np.linalg.norm(light))
    expected = np.round(np.array([200, 100, 50]) * intensity)
    inside = out.instance == 0
    assert inside.sum() > 400
    assert np.abs(out.image[inside].astype(int) - expected).max() <= 1
    assert (out.image[~inside] == 0).all()
    assert np.allclose(out.depth[inside], 2.0, atol=1e-5) and np.isinf(out.depth[~inside]).all()


def test_light_from_behind_leaves_ambient_only():
    out = shade([_plate()], [PLATE_FACES], CAMERA, [(200, 100, 50)], light_dir=(0, 0, 1),
                ambient=0.4, return_ids=True)
    inside = out.instance == 0
    assert np.abs(out.image[inside].astype(int) - np.array([80, 40, 20])).max() <= 1


def test_per_face_colours_and_face_ids():
    colours = np.array([[255, 0, 0], [0, 0, 255]], dtype=np.uint8)
    out = shade([_plate()], [PLATE_FACES], CAMERA, [colours], ambient=1.0, return_ids=True)
    first, second = out.face_id == 0, out.face_id == 1
    assert first.sum() > 100 and second.sum() > 100
    assert (out.image[first] == [255, 0, 0]).all() and (out.image[second] == [0, 0, 255]).all()


def test_background_and_alpha_blending():
    background = np.full((48, 64, 3), 100, dtype=np.uint8)
    out = shade([_plate()], [PLATE_FACES], CAMERA, [(250, 250, 250)], background=background,
                ambient=1.0, alpha=0.5, return_ids=True)
    inside = out.instance == 0
    assert np.abs(out.image[inside].astype(int) - 175).max() <= 1
    assert (out.image[~inside] == 100).all()
    with pytest.raises(ReconError, match="background"):
        shade([_plate()], [PLATE_FACES], CAMERA, background=background[:10])


def test_instance_buffer_matches_differentiable_visibility():
    near_v, near_f = _box((0.4, 0.4, 0.4), (0.0, 0.0, 2.0))
    far_v, far_f = _box((0.5, 0.5, 0.5), (0.25, 0.1, 3.0))
    out = shade([near_v, far_v], [near_f, far_f], CAMERA, return_ids=True)
    render = render_meshes([torch.from_numpy(near_v), torch.from_numpy(far_v)],
                           [torch.from_numpy(near_f), torch.from_numpy(far_f)], CAMERA)
    front = torch.where(render.coverage[0], 0, torch.where(render.coverage[1], 1, -1))
    assert (out.instance == front.numpy()).mean() >= 0.999
    masks = out.visible_masks(2)
    assert masks.shape == (2, 48, 64) and not (masks[0] & masks[1]).any()
    assert masks[1].sum() > 20


def test_supersampling_smooths_edges_and_keeps_pixel_centre_buffers():
    plate = _plate() + np.float32([0.013, 0.021, 0.0])  # edges off the pixel grid
    plain = shade([plate], [PLATE_FACES], CAMERA, [(255, 255, 255)], ambient=1.0,
                  background_colour=(0, 0, 0), return_ids=True)
    smooth = shade([plate], [PLATE_FACES], CAMERA, [(255, 255, 255)], ambient=1.0,
                   background_colour=(0, 0, 0), supersample=3, return_ids=True)
    assert np.array_equal(plain.instance, smooth.instance)
    assert set(np.unique(plain.image)) <= {0, 255}
    partial = (smooth.image[..., 0] > 0) & (smooth.image[..., 0] < 255)
    assert partial.sum() > 20
    # Total brightness ~ the plate's projected area (0.8 f / 2)^2 = 576 pixels.
    assert abs(smooth.image[..., 0].sum() / 255.0 - 576.0) < 0.05 * 576.0


def test_fit_view_keeps_every_vertex_in_the_picture():
    rng = np.random.default_rng(0)
    vertices = [rng.normal(size=(50, 3)).astype(np.float32) * [1.0, 0.5, 0.3] + [0, 0, 4],
                rng.normal(size=(30, 3)).astype(np.float32) * 0.2 + [1.5, 0.2, 7.0]]
    for rotation in (SIDE, TOP):
        moved, camera = fit_view(vertices, rotation, 200)
        points = np.concatenate(moved)
        assert (points[:, 2] > 0).all()
        uv = camera.project(points.astype(np.float64))
        assert (uv >= 0).all() and (uv[:, 0] <= 199).all() and (uv[:, 1] <= 199).all()
        assert uv[:, 0].max() - uv[:, 0].min() > 120  # it fills the picture
    # Top view: farther from the input camera (larger z) is higher up in the picture.
    moved, camera = fit_view(vertices, TOP, 200)
    assert camera.project(moved[1].astype(np.float64))[:, 1].mean() < \
        camera.project(moved[0].astype(np.float64))[:, 1].mean()
    # Side view: depth runs along the picture's x axis.
    moved, camera = fit_view(vertices, SIDE, 200)
    assert camera.project(moved[1].astype(np.float64))[:, 0].mean() > \
        camera.project(moved[0].astype(np.float64))[:, 0].mean()


def _scene(with_image=True):
    camera = Camera.default(80, 60)
    person_v, person_f = _box((0.5, 1.7, 0.3), (-0.4, 0.1, 4.0))
    bench_v, bench_f = _box((1.0, 0.5, 0.4), (0.6, 0.5, 5.0))
    image = np.full((60, 80, 3), 40, dtype=np.uint8) if with_image else None
    return Scene(camera, [Instance("h0", "human", "person", person_v, person_f),
                          Instance("o0", "object", "bench", bench_v, bench_f)], image=image)


def test_scene_views_shapes_and_content():
    views = scene_views(_scene(), size=128, supersample=1)
    assert set(views) == {"overlay", "side", "top"}
    assert views["overlay"].shape == (96, 128, 3)
    assert views["side"].shape == views["top"].shape == (128, 128, 3)
    for name, image in views.items():
        assert image.dtype == np.uint8
        background = (40, 40, 40) if name == "overlay" else (235, 235, 235)
        drawn = (image != background).any(-1)
        assert 200 < drawn.sum() < drawn.size, name
    # Each instance shows in its own colour in the side and top views.
    for name in ("side", "top"):
        colours = {tuple(c) for c in views[name].reshape(-1, 3)}
        assert len(colours) > 3


def test_scene_views_without_image_and_with_colour_map():
    views = scene_views(_scene(with_image=False), size=64,
                        colours={"o0": (255, 0, 0)}, supersample=2)
    assert views["overlay"].shape == (48, 64, 3)
    assert (views["overlay"][0, 0] == 255).all()  # white where no image
    with pytest.raises(ReconError, match="colours"):
        scene_views(_scene(), size=64, colours=[(1, 2, 3)])


def test_shade_rejects_bad_colours():
    with pytest.raises(ReconError, match="colours"):
        shade([_plate()], [PLATE_FACES], CAMERA, [np.zeros((5, 3), np.uint8)])
