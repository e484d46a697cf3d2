"""The built-in default suite ``synth-v1``: generated on first use into the cache.

The suite is 24 scenes (six of each kind: hh, ho, mixed, occluded) from seed 1. It is not
committed: ``default_suite_root`` generates it once (about a minute) under
``<cache.dir>/suites/synth-v1`` and reuses it afterwards. A marker written last holds a hash of
the generator's sources: a half-written suite (an interrupted first run) or one made by other
sources is generated again.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import shutil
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


def generator_version() -> str:
    """A hash of the sources that decide the suite's content (generator, exemplars, poses)."""
    import recon

    base = Path(recon.__file__).parent
    files = sorted([*base.glob("data/*.py"), *base.glob("objects/*.py"),
                    base / "bodies" / "poses.py", base / "categories.py",
                    *base.glob("render/shaded.py")])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _is_current(root: Path) -> bool:
    done = root / _DONE
    return done.is_file() and done.read_text().strip() == generator_version()


def ensure_default_suite(cache_dir: str | Path | None = None, device: str = "cpu") -> Path:
    """The folder of the default suite, generating it first if needed (process-safe). A
    suite made by other generator sources is made again."""
    root = suite_root(cache_dir)
    if _is_current(root):
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / f".{SUITE_NAME}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _is_current(root):
            if root.exists():
                shutil.rmtree(root)
            from recon.bodies import load_body_model
            from recon.data.generate import generate_suite
            from recon.objects import load_library

            log.info("generating the default suite %s into %s (first use only)", SUITE_NAME, root)
            generate_suite(root, SUITE_SEED, SUITE_COUNT, None,
                           load_body_model("anny", device=device), load_library())
            (root / _DONE).write_text(generator_version() + "\n")
    return root


def default_suite_root(cfg=None) -> Path:
    """Entry point for the harness: the cache dir from the job config when it has one."""
    cache_dir = None
    if cfg is not None:
        cache = cfg.get("cache") if hasattr(cfg, "get") else None
        if cache is not None and cache.get("dir"):
            cache_dir = cache.get("dir")
    return ensure_default_suite(cache_dir)
