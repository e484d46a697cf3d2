"""A content-keyed on-disk cache, safe when several processes share it.

Values are written to a temporary file and renamed into place, so a reader sees either no
entry or a whole one; two writers of the same key write the same content, so the last
rename wins harmlessly.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def content_key(*parts: Any) -> str:
    """A stable hex key from arrays, bytes, strings and JSON-able values."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str((part.dtype.str, part.shape)).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        elif isinstance(part, bytes):
            h.update(part)
        else:
            h.update(json.dumps(part, sort_keys=True, default=str).encode())
        h.update(b"\x1f")
    return h.hexdigest()[:32]


class DiskCache:
    """Arrays by key under ``root/<namespace>/``; ``enabled=False`` computes every time."""

    def __init__(self, root: str | Path | None, enabled: bool = True):
        self.root = Path(root) if root is not None else None
        self.enabled = enabled and root is not None
        self.hits = 0
        self.misses = 0

    def _path(self, namespace: str, key: str) -> Path:
        assert self.root is not None
        return self.root / namespace / key[:2] / f"{key}.npz"

    def get_or_compute(self, namespace: str, key: str,
                       compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """Load the arrays stored under ``key`` or compute, store and return them."""
        if not self.enabled:
            return compute()
        path = self._path(namespace, key)
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as data:
                    value = {k: data[k] for k in data.files}
                self.hits += 1
                return value
            except (OSError, ValueError):
                pass  # a damaged entry is recomputed and replaced
        self.misses += 1
        value = compute()
        self._store(path, value)
        return value

    def _store(self, path: Path, value: dict[str, np.ndarray]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        np.savez(buf, **value)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(buf.getvalue())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
