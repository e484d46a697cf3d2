"""Test-wide settings: one torch thread per process (steadier when cores are shared) and the
body model cache from the environment."""

import os

import torch

os.environ.setdefault("ANNY_CACHE_DIR", os.path.expanduser("~/.cache/anny"))
torch.set_num_threads(1)
