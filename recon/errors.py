"""The one error type the project raises for bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any


class ReconError(Exception):
    """Bad input or a failed step, with a message a user can act on.

    The CLIs catch this type, print its message and exit non-zero without a traceback.
    """


def input_error(source: str | Path | None, field: str, value: Any, expected: str) -> ReconError:
    """Build a ReconError naming the file (or other source), the field, the value and what was
    expected, in one consistent wording."""
    shown = repr(value)
    if len(shown) > 120:
        shown = shown[:117] + "..."
    where = f"{source}: " if source is not None else ""
    return ReconError(f"{where}field '{field}' is {shown}; expected {expected}")
