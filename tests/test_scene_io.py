import json

import numpy as np
import pytest
import trimesh

from recon.errors import ReconError
from recon.scene import Camera, Instance, Scene, decode_mask, encode_mask
from recon.scene_io import read_scene, write_scene


def _scene() -> Scene:
    cam = Camera.default(64, 48)
    box = trimesh.creation.box((0.4, 0.4, 0.4))
    verts = (box.vertices + [0.0, 0.0, 3.0]).astype(np.float32)
    mask = np.zeros((48, 64), bool)
    mask[10:30, 20:40] = True
    image = (np.arange(48 * 64 * 3) % 251).astype(np.uint8).reshape(48, 64, 3)
    inst = Instance("h0", "human", "person", verts, np.asarray(box.faces), mask=mask, score=0.9)
    obj = Instance("o0", "object", "bench", verts + np.float32(0.5), np.asarray(box.faces))
    return Scene(cam, [inst, obj], image=image, meta={"seed": 3})


def test_round_trip(tmp_path):
    scene = _scene()
    write_scene(scene, tmp_path)
    back = read_scene(tmp_path)
    assert back.camera == scene.camera
    assert np.array_equal(back.image, scene.image)
    for a, b in zip(scene.instances, back.instances, strict=True):
        assert (a.id, a.kind, a.category) == (b.id, b.kind, b.category)
        assert np.array_equal(a.vertices, b.vertices)
        assert np.array_equal(a.faces, b.faces)
        if a.mask is None:
            assert b.mask is None
        else:
            assert np.array_equal(a.mask, b.mask)
    assert back.instances[0].bbox == (20.0, 10.0, 40.0, 30.0)
    assert back.meta == {"seed": 3}


def test_rle_round_trip_random():
    rng = np.random.default_rng(0)
    m = rng.random((37, 53)) > 0.6
    assert np.array_equal(decode_mask(encode_mask(m)), m)


def test_camera_scaling_and_crop():
    cam = Camera.default(640, 480)
    small = cam.scaled_to(320)
    assert (small.width, small.height, small.f) == (320, 240, 320.0)
    p = np.array([[0.3, -0.2, 4.0]])
    assert np.allclose((cam.project(p) + 0.5) / 2 - 0.5, small.project(p))
    crop = cam.crop(100, 50, 200, 256)
    assert np.allclose((cam.project(p) - [100, 50] + 0.5) * 256 / 200 - 0.5, crop.project(p))


def _corrupt(tmp_path, edit):
    write_scene(_scene(), tmp_path)
    doc = json.loads((tmp_path / "scene.json").read_text())
    edit(doc, tmp_path)
    (tmp_path / "scene.json").write_text(json.dumps(doc))


@pytest.mark.parametrize("edit, words", [
    (lambda d, p: d.update(format="recon-scene/9"), ["format", "recon-scene/9", "recon-scene/1"]),
    (lambda d, p: (p / "meshes/h0.ply").unlink(), ["instances[0].mesh", "missing"]),
    (lambda d, p: d["instances"][0]["mask"].update(size=[10, 10]),
     ["instances[0].mask.size", "[10, 10]", "[48, 64]"]),
    (lambda d, p: d["instances"][0].update(bbox=[0, 0, 500, 20]),
     ["instances[0].bbox", "500", "64x48"]),
    (lambda d, p: d["instances"][1].update(kind="animal"), ["instances[1].kind", "animal"]),
    (lambda d, p: d["camera"].update(f=-1), ["camera.f", "-1", "positive"]),
])
def test_malformed_scene_names_field(tmp_path, edit, words):
    _corrupt(tmp_path, edit)
    with pytest.raises(ReconError) as err:
        read_scene(tmp_path)
    msg = str(err.value)
    assert "scene.json" in msg
    for word in words:
        assert word in msg


def test_non_finite_and_empty_mesh(tmp_path):
    scene = _scene()
    scene.instances[0].vertices[3, 1] = np.nan
    write_scene(scene, tmp_path)
    with pytest.raises(ReconError, match=r"instances\[0\]\.mesh.*NaN"):
        read_scene(tmp_path)
    scene = _scene()
    scene.instances[1].faces = np.zeros((0, 3), np.int64)
    write_scene(scene, tmp_path)
    with pytest.raises(ReconError, match=r"instances\[1\]\.mesh.*non-empty"):
        read_scene(tmp_path)


def test_missing_scene_file(tmp_path):
    with pytest.raises(ReconError, match="scene.json: file not found"):
        read_scene(tmp_path / "nope")
