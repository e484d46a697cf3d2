"""The built-in suites, generated on first use into the cache.

- ``synth-v3`` (the default): synth-v2's splits (same names, seeds and counts) drawn with
  every object's size from its category's real adult range, the distribution the method's
  size prior is (``recon.objects.sizes``); everything else as synth-v2.
- ``synth-v2``: the benchmark before synth-v3, kept reproducible by name: 48 scenes in two
  splits of different seeds, each 24 scenes (six per kind: hh, ho, mixed, occluded). ``tune``
  (seed 21) is the only split that weights and settings may be tuned on; ``test`` (seed 22) is
  where published figures come from. Two more splits hold only the occluded kind, for the
  occlusion-aware object fit, whose effects six scenes cannot resolve: ``tune-occluded``
  (seed 24, 24 scenes, tuning only) and ``test-occluded`` (seed 23, 24 scenes, held out).
  Two hold only the uneven kind (``recon.data.uneven``: people on a kerb, seated, riding or
  in the air beside people standing on the main ground, the ground sometimes sloping), where
  one ground plane under everyone is wrong: ``tune-uneven`` (seed 25, 24 scenes, tuning only)
  and ``test-uneven`` (seed 26, 24 scenes, held out).
- ``synth-v1``: the earlier benchmark (library exemplars, one camera; ``recon.data.synth``),
  24 scenes from seed 1, one split (``all``), kept reproducible by name for comparison.

A suite is not committed: :func:`ensure_suite` generates it once under
``<cache.dir>/suites/<name>/<split>`` and reuses it afterwards. A marker written last holds a
hash of the generator's sources: a half-written suite (an interrupted first run) or one made
by other sources is generated again.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from recon.errors import input_error

_DONE = ".complete"

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Split:
    seed: int
    count: int
    kind: str | None = None  # every scene of this kind; None cycles through the kinds


@dataclass(frozen=True)
class SuiteSpec:
    version: str  # generator version, recon.data.synth.SETTINGS
    splits: dict[str, Split]
    flat: bool = False  # one split stored at the suite's root (synth-v1's layout)


V2_SPLITS = {"tune": Split(21, 24), "test": Split(22, 24),
             "tune-occluded": Split(24, 24, "occluded"),
             "test-occluded": Split(23, 24, "occluded"),
             "tune-uneven": Split(25, 24, "uneven"),
             "test-uneven": Split(26, 24, "uneven")}
SUITES = {
    "synth-v3": SuiteSpec("v3", V2_SPLITS),
    "synth-v2": SuiteSpec("v2", V2_SPLITS),
    "synth-v1": SuiteSpec("v1", {"all": Split(1, 24)}, flat=True),
}
DEFAULT_SUITE = "synth-v3"
DEFAULT_SPLIT = "test"


def default_cache_dir() -> Path:
    return Path(os.environ.get("RECON_CACHE_DIR", Path.home() / ".cache" / "recon"))


def suite_spec(name: str) -> SuiteSpec:
    if name not in SUITES:
        raise input_error("config", "data.suite", name, "one of " + ", ".join(SUITES))
    return SUITES[name]


def resolve_split(name: str, split: str | None) -> str:
    """The split ``split`` of suite ``name``; a one-split suite accepts any value."""
    spec = suite_spec(name)
    if len(spec.splits) == 1:
        return next(iter(spec.splits))
    split = split or DEFAULT_SPLIT
    if split not in spec.splits:
        raise input_error("config", "data.split", split,
                          f"one of {', '.join(spec.splits)} for suite {name}")
    return split


def suite_root(name: str = DEFAULT_SUITE, split: str | None = None,
               cache_dir: str | Path | None = None) -> Path:
    split = resolve_split(name, split)
    base = Path(cache_dir or default_cache_dir()) / "suites" / name
    return base if suite_spec(name).flat else base / split


def generator_version() -> str:
    """A hash of the sources that decide a suite's content (generator, objects, poses, the
    formats it writes)."""
    import recon

    base = Path(recon.__file__).parent
    files = sorted([*base.glob("data/*.py"), *base.glob("objects/*.py"),
                    base / "bodies" / "poses.py", base / "categories.py",
                    base / "inputs" / "humans_json.py", base / "inputs" / "camera_json.py",
                    *base.glob("render/shaded.py")])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _is_current(root: Path) -> bool:
    done = root / _DONE
    return done.is_file() and done.read_text().strip() == generator_version()


def ensure_suite(name: str = DEFAULT_SUITE, split: str | None = None,
                 cache_dir: str | Path | None = None, device: str = "cpu") -> Path:
    """The folder of a built-in suite's split, generating it first if needed
    (process-safe). A split made by other generator sources is made again."""
    split = resolve_split(name, split)
    spec = suite_spec(name)
    root = suite_root(name, split, cache_dir)
    if _is_current(root):
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / f".{name}-{split}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _is_current(root):
            if root.exists():
                shutil.rmtree(root)
            from recon.bodies import load_body_model
            from recon.data.generate import generate_suite
            from recon.objects import load_library

            log.info("generating the built-in suite %s, split %s, into %s (first use only)",
                     name, split, root)
            part = spec.splits[split]
            generate_suite(root, part.seed, part.count, part.kind,
                           load_body_model("anny", device=device), load_library(),
                           version=spec.version)
            (root / _DONE).write_text(generator_version() + "\n")
    return root


def default_suite_root(cfg=None) -> Path:
    """Entry point for the harness: the suite, split and cache dir from the job config."""
    name, split, cache_dir = DEFAULT_SUITE, None, None
    if cfg is not None:
        data = cfg.get("data")
        if data is not None:
            name = data.get("suite") or DEFAULT_SUITE
            split = data.get("split")
        cache = cfg.get("cache")
        if cache is not None and cache.get("dir"):
            cache_dir = cache.get("dir")
    return ensure_suite(name, split, cache_dir)


def ensure_default_suite(cache_dir: str | Path | None = None, device: str = "cpu") -> Path:
    """The default suite's split that figures come from (synth-v3, test)."""
    return ensure_suite(DEFAULT_SUITE, DEFAULT_SPLIT, cache_dir, device)
