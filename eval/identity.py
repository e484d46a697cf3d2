"""What a job computes, whatever scenes it ran: the key that makes jobs one row.

``recon.harness.run_key`` hashes the resolved config (less Hydra's node, the job's name, the
cache and the thread count) and the code version: the same key, the same result. Two jobs of
one sweep can compute the same thing and still differ in that key when they took different
scenes of the same data (``data.suite_scenes=8`` and ``null``, ``data.limit``,
``data.scenes``): on the scenes both ran they give the same values. :func:`job_identity`
leaves those scene selections out too, so such jobs are one row of a report, its scenes the
union of theirs.
"""

from __future__ import annotations

import copy
import hashlib
import json
from typing import Any

from recon.harness.run_key import RUNTIME_KEYS

SCENE_SELECTION_KEYS = ("data.suite_scenes", "data.limit", "data.scenes")


def _drop(doc: dict, dotted: str) -> None:
    *parents, leaf = dotted.split(".")
    node: Any = doc
    for part in parents:
        node = node.get(part) if isinstance(node, dict) else None
    if isinstance(node, dict):
        node.pop(leaf, None)


def _resolved(doc: dict) -> Any:
    """The config with its interpolations resolved where they can be outside Hydra, else as
    saved."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.to_container(OmegaConf.create(doc), resolve=True)
    except (OmegaConfBaseException, ValueError, TypeError):
        return doc


def job_identity(config: dict, code: str | None) -> str:
    """Hex key of ``config`` (a job's saved ``.hydra/config.yaml``) without the runtime keys
    and the scene selection, together with the code version ``code``."""
    doc = copy.deepcopy(config)
    for dotted in (*RUNTIME_KEYS, *SCENE_SELECTION_KEYS):
        _drop(doc, dotted)
    payload = {"config": _resolved(doc), "code": code}
    blob = json.dumps(payload, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]
