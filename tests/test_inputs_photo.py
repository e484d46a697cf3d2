"""Photos: EXIF orientation applied, the focal length from EXIF by the documented rules, the
option and PHOSA's default; unreadable files named."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from recon.errors import ReconError
from recon.inputs.photo import load_photo


def _pattern(h: int = 30, w: int = 40) -> np.ndarray:
    a = np.zeros((h, w, 3), np.uint8)
    a[:10, :6] = (255, 0, 0)  # a red block in the stored top-left corner
    a[-5:, :, 2] = 200
    return a


def _save(path, array, orientation=None, exif_tags=None, **kw):
    exif = Image.Exif()
    if orientation is not None:
        exif[0x0112] = orientation
    ifd = exif.get_ifd(0x8769)
    for tag, value in (exif_tags or {}).items():
        ifd[tag] = value
    Image.fromarray(array).save(path, exif=exif, **kw)
    return path


@pytest.mark.parametrize(("orientation", "expected"), [
    (1, lambda a: a), (3, lambda a: np.rot90(a, 2)), (6, lambda a: np.rot90(a, -1)),
    (8, lambda a: np.rot90(a, 1)), (2, lambda a: a[:, ::-1])])
def test_exif_orientation_is_applied(tmp_path, orientation, expected):
    stored = _pattern()
    photo = load_photo(_save(tmp_path / "p.png", stored, orientation))
    np.testing.assert_array_equal(photo.image, expected(stored))
    h, w = photo.image.shape[:2]
    assert (photo.camera.width, photo.camera.height) == (w, h)
    assert photo.details["exif_orientation"] == orientation


def test_jpeg_rotated_by_exif_has_the_block_top_right(tmp_path):
    photo = load_photo(_save(tmp_path / "p.jpg", _pattern(), 6, quality=95))
    assert photo.image.shape == (40, 30, 3)
    assert photo.image[:5, 22:, 0].mean() > 200 and photo.image[:5, :8, 0].mean() < 60


def test_focal_from_the_focal_plane_resolution(tmp_path):
    tags = {0x920A: 4.25, 0xA20E: 1000.0, 0xA210: 4, 0xA405: 26}  # 4.25 mm at 1000 px/mm
    photo = load_photo(_save(tmp_path / "p.jpg", _pattern(), exif_tags=tags))
    assert photo.focal_source == "exif"
    assert photo.camera.f == pytest.approx(4250.0)
    inch = {0x920A: 50.0, 0xA20E: 2540.0, 0xA210: 2}  # 2540 px/inch = 100 px/mm
    assert load_photo(_save(tmp_path / "q.jpg", _pattern(), exif_tags=inch)).camera.f == \
        pytest.approx(5000.0)


def test_focal_plane_resolution_follows_a_resize(tmp_path):
    tags = {0x920A: 50.0, 0xA20E: 100.0, 0xA210: 4, 0xA002: 400}  # captured 400 wide, now 40
    photo = load_photo(_save(tmp_path / "p.jpg", _pattern(), exif_tags=tags))
    assert photo.camera.f == pytest.approx(5000.0 * 40 / 400)


def test_focal_from_the_35mm_equivalent_over_the_diagonal(tmp_path):
    photo = load_photo(_save(tmp_path / "p.jpg", _pattern(), 6, exif_tags={0xA405: 26}))
    assert photo.focal_source == "exif"
    assert photo.camera.f == pytest.approx(26 * math.hypot(30, 40) / math.hypot(36, 24))


def test_option_overrides_exif_and_default_is_the_long_side(tmp_path):
    path = _save(tmp_path / "p.jpg", _pattern(), exif_tags={0xA405: 26})
    photo = load_photo(path, focal=123.0)
    assert (photo.camera.f, photo.focal_source) == (123.0, "option")
    assert photo.details["exif_focal_px"] > 0  # what EXIF said is still recorded
    plain = load_photo(_save(tmp_path / "q.png", _pattern()))
    assert (plain.camera.f, plain.focal_source) == (40.0, "default")
    assert (plain.camera.cx, plain.camera.cy) == (20.0, 15.0)


def test_zero_exif_focal_is_ignored(tmp_path):
    photo = load_photo(_save(tmp_path / "p.jpg", _pattern(), exif_tags={0xA405: 0}))
    assert photo.focal_source == "default"


def test_grey_and_16_bit_images_become_rgb(tmp_path):
    grey = (np.arange(40 * 30).reshape(30, 40) % 256).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "g.png")
    image = load_photo(tmp_path / "g.png").image
    assert image.shape == (30, 40, 3) and np.array_equal(image[..., 1], grey)
    deep = (grey.astype(np.uint16) * 257)
    Image.fromarray(deep).save(tmp_path / "d.png")
    assert np.abs(load_photo(tmp_path / "d.png").image[..., 0].astype(int) - grey).max() <= 1


def test_bad_files_and_focal_are_named(tmp_path):
    with pytest.raises(ReconError, match="missing.jpg: file not found"):
        load_photo(tmp_path / "missing.jpg")
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"this is not a jpeg")
    with pytest.raises(ReconError, match=r"bad\.jpg: field 'image'.*readable JPEG or PNG"):
        load_photo(bad)
    good = _save(tmp_path / "p.png", _pattern())
    for focal in (0.0, -3.0, float("nan"), float("inf")):
        with pytest.raises(ReconError, match="focal"):
            load_photo(good, focal=focal)
