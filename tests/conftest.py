"""Test-wide settings: one torch thread per process (steadier when cores are shared) and the
body model cache from the environment."""

import os

import torch

os.environ.setdefault("ANNY_CACHE_DIR", os.path.expanduser("~/.cache/anny"))
torch.set_num_threads(1)


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def body_model():
    from recon.bodies import load_body_model

    return load_body_model("anny")


@pytest.fixture(scope="session")
def occluded_suite(tmp_path_factory, body_model):
    """Three synth-v1 scenes of the 'occluded' kind (an object behind two people)."""
    from recon.data.generate import generate_suite
    from recon.objects import load_library

    out = tmp_path_factory.mktemp("occluded")
    return generate_suite(out, seed=11, count=3, kind="occluded", model=body_model,
                          library=load_library(), version="v1")
