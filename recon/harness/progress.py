"""Progress bars that stay quiet when the output is not a terminal (logs, sweeps)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def progress(items: Iterable[T], desc: str, total: int | None = None) -> Iterator[T]:
    """``tqdm`` over ``items``; ``disable=None`` turns it off when stderr is not a TTY."""
    yield from tqdm(items, desc=desc, total=total, disable=None, leave=False, unit="scene")
