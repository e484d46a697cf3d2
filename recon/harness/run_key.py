"""What identifies a job's result: the resolved config and the code that computes it.

``run_key`` hashes the resolved config (without Hydra's node and the keys that only say where
or how fast a job runs) together with :func:`code_version`. Two jobs with the same key
compute the same thing, so a sweep re-run skips a job whose ``status.json`` is ok for it.

``RECON_CODE_VERSION``, when set, is used as the code version instead of hashing the sources
(e.g. a release tag or commit shared by every node of a cluster, or to keep resuming a sweep
across edits known not to change results). Whoever sets it vouches that it names the code.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf, open_dict

# Keys that do not change what a job computes (dotted paths into the config).
RUNTIME_KEYS = ("hydra", "name", "cache", "optim.threads")
# Source trees whose contents make up the code version.
CODE_PACKAGES = ("recon", "eval")
DISTRIBUTION = "recon-coherent"
CODE_VERSION_ENV = "RECON_CODE_VERSION"
_REPORTED_PACKAGES = (DISTRIBUTION, "torch", "numpy", "anny", "trimesh", "opencv-python-headless",
                      "hydra-core", "omegaconf", "rerun-sdk", "pycocotools", "scipy", "warp-lang")


def keyed_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as plain data, without the runtime keys."""
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.pop("hydra", None)  # Hydra's node holds runtime-only values
    container = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    assert isinstance(container, dict)
    for dotted in RUNTIME_KEYS:
        *parents, leaf = dotted.split(".")
        node: Any = container
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(leaf, None)
    return container


def run_key(cfg: DictConfig, code: str | None = None) -> str:
    """Stable hex key of the resolved config plus the code version."""
    payload = {"config": keyed_config(cfg), "code": code if code is not None else code_version()}
    blob = json.dumps(payload, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _package_version() -> str:
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "0+unknown"


def source_hash(roots: list[Path]) -> str:
    """Hash of the ``.py`` files under ``roots`` (paths relative to each root's parent)."""
    h = hashlib.sha256()
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            h.update(str(path.relative_to(root.parent)).encode() + b"\0")
            h.update(path.read_bytes() + b"\0")
    return h.hexdigest()[:12]


def code_version() -> str:
    """``<package version>+<hash of the recon/ and eval/ sources>``, or ``RECON_CODE_VERSION``."""
    pinned = os.environ.get(CODE_VERSION_ENV)
    return pinned if pinned else _hashed_code_version()


@lru_cache(maxsize=1)
def _hashed_code_version() -> str:
    import importlib.util

    roots = []
    for name in CODE_PACKAGES:
        spec = importlib.util.find_spec(name)
        locations = spec.submodule_search_locations if spec is not None else None
        roots += [Path(p).resolve() for p in (locations or []) if Path(p).is_dir()][:1]
    return f"{_package_version()}+{source_hash(roots)}"


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages that shape a result (None when absent)."""
    versions: dict[str, str | None] = {}
    for name in _REPORTED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions
