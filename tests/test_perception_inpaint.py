"""Inpainters fill holes from their surroundings and leave the rest alone."""

from __future__ import annotations

import numpy as np
import pytest

from recon.errors import ReconError
from recon.perception import BiharmonicInpainter, Inpainter, OpenCVInpainter, make_inpainter


def _hole(shape=(40, 50)):
    mask = np.zeros(shape, bool)
    mask[15:25, 20:32] = True
    return mask


@pytest.mark.parametrize("name", ["telea", "ns", "biharmonic"])
def test_fills_a_constant_image_with_its_colour(name):
    image = np.empty((40, 50, 3), np.uint8)
    image[:] = (200, 60, 20)
    mask = _hole()
    damaged = image.copy()
    damaged[mask] = (0, 255, 0)
    inpainter = make_inpainter(name)
    assert isinstance(inpainter, Inpainter) and inpainter.name == name
    out = inpainter.inpaint(damaged, mask)
    assert out.shape == image.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - image).max() <= 2  # Telea rounds its weighted means
    np.testing.assert_array_equal(out[~mask], damaged[~mask])


def test_biharmonic_reproduces_a_linear_ramp_on_its_crop():
    xs = np.arange(50, dtype=float)
    ramp = np.stack([40 + 3 * xs, 200 - 2 * xs, np.full(50, 90.0)], -1)
    image = np.repeat(ramp[None], 40, axis=0).astype(np.uint8)
    mask = _hole()
    damaged = image.copy()
    damaged[mask] = 0
    out = BiharmonicInpainter(margin=4).inpaint(damaged, mask)
    assert np.abs(out.astype(int) - image).max() <= 2  # biharmonic is exact for linear data


def test_empty_mask_returns_the_image():
    image = np.random.default_rng(0).integers(0, 255, (20, 30, 3), dtype=np.uint8)
    for name in ("telea", "biharmonic"):
        out = make_inpainter(name).inpaint(image, np.zeros((20, 30), bool))
        np.testing.assert_array_equal(out, image)


def test_factory_and_params():
    telea = make_inpainter("telea", radius=3)
    assert isinstance(telea, OpenCVInpainter) and telea.params == {"radius": 3.0}
    assert make_inpainter("ns").params == {"radius": 5.0}
    assert make_inpainter("biharmonic", margin=6).params == {"margin": 6}
    with pytest.raises(ReconError, match="'lama'"):
        make_inpainter("lama")
    with pytest.raises(ReconError, match="radius"):
        make_inpainter("telea", radius=0)
    with pytest.raises(ReconError, match="params"):
        make_inpainter("ns", margin=3)
    with pytest.raises(ReconError, match="mask"):
        telea.inpaint(np.zeros((5, 5, 3), np.uint8), np.zeros((4, 5), bool))


def test_exemplar_inpainting_continues_structure_that_diffusion_blurs():
    """Vertical stripes with a rectangular hole: copying known patches restores the stripes;
    Telea's diffusion smears them."""
    from recon.perception import make_inpainter

    h = w = 96
    image = np.zeros((h, w, 3), np.uint8)
    stripes = (np.arange(w) // 8) % 2 == 0
    image[:, stripes] = (200, 60, 30)
    image[:, ~stripes] = (20, 90, 200)
    hole = np.zeros((h, w), bool)
    hole[30:60, 35:58] = True
    filled = make_inpainter("exemplar").inpaint(image, hole)
    blurred = make_inpainter("telea").inpaint(image, hole)
    err = np.abs(filled.astype(int) - image.astype(int))[hole].mean()
    err_telea = np.abs(blurred.astype(int) - image.astype(int))[hole].mean()
    assert err < 2.0 < 20.0 < err_telea
    assert np.array_equal(filled[~hole], image[~hole])


def test_exemplar_inpainter_rejects_bad_settings():
    from recon.errors import ReconError
    from recon.perception import make_inpainter

    with pytest.raises(ReconError, match="patch"):
        make_inpainter("exemplar", patch=4)
    with pytest.raises(ReconError, match="some known pixels"):
        make_inpainter("exemplar").inpaint(np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), bool))
