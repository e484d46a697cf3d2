"""The built-in default suite ``synth-v1``: generated on first use into the cache.

The suite is 24 scenes (six of each kind: hh, ho, mixed, occluded) from seed 1. It is not
committed: ``default_suite_root`` generates it once (about a minute) under
``<cache.dir>/suites/synth-v1`` and reuses it afterwards; a marker file written last makes a
half-written suite (an interrupted first run) regenerate.
"""

from __future__ import annotations

import fcntl
import logging
import os
from pathlib import Path

SUITE_NAME = "synth-v1"
SUITE_SEED = 1
SUITE_COUNT = 24
_DONE = ".complete"

log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    return Path(os.environ.get("RECON_CACHE_DIR", Path.home() / ".cache" / "recon"))


def suite_root(cache_dir: str | Path | None = None) -> Path:
    return Path(cache_dir or default_cache_dir()) / "suites" / SUITE_NAME


def ensure_default_suite(cache_dir: str | Path | None = None, device: str = "cpu") -> Path:
    """The folder of the default suite, generating it first if needed (process-safe)."""
    root = suite_root(cache_dir)
    if (root / _DONE).is_file():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / f".{SUITE_NAME}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (root / _DONE).is_file():
            from recon.bodies import load_body_model
            from recon.data.generate import generate_suite
            from recon.objects import load_library

            log.info("generating the default suite %s into %s (first use only)", SUITE_NAME, root)
            generate_suite(root, SUITE_SEED, SUITE_COUNT, None,
                           load_body_model("anny", device=device), load_library())
            (root / _DONE).write_text("ok\n")
    return root


def default_suite_root(cfg=None) -> Path:
    """Entry point for the harness: the cache dir from the job config when it has one."""
    cache_dir = None
    if cfg is not None:
        cache = cfg.get("cache") if hasattr(cfg, "get") else None
        if cache is not None and cache.get("dir"):
            cache_dir = cache.get("dir")
    return ensure_default_suite(cache_dir)
