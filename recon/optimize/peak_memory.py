"""Peak memory of one stage: the process's resident set (CPU) or torch's allocator (CUDA).

On Linux the kernel's high-water mark of the resident set (``VmHWM``) is reset on entry
(``/proc/self/clear_refs``) and read on exit, so the peak is the stage's own, not the
process's so far; where that cannot be reset the peak is the process's lifetime peak
(``ru_maxrss``), an upper bound. On a CUDA device it is ``torch.cuda.max_memory_allocated``
over the stage. Stages measured this way must not nest (the reset is process-wide).
"""

from __future__ import annotations

import re
import resource
import sys
from pathlib import Path

import torch

_STATUS = Path("/proc/self/status")
_CLEAR_REFS = Path("/proc/self/clear_refs")


def _reset_rss_peak() -> bool:
    try:
        _CLEAR_REFS.write_text("5")  # 5: reset the peak resident set size
        return True
    except OSError:
        return False


def _rss_peak_mb() -> float:
    try:
        found = re.search(r"VmHWM:\s+(\d+)\s+kB", _STATUS.read_text())
        if found:
            return int(found.group(1)) / 1024.0
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


class PeakMemory:
    """``with PeakMemory(device) as m: ...`` then ``m.peak_mb`` (MiB) and ``m.kind``
    ("rss": the stage's own resident-set peak, "rss_lifetime": the process's, "cuda":
    allocated device memory)."""

    def __init__(self, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        self.peak_mb = float("nan")
        self.kind = "cuda" if self.device.type == "cuda" else "rss"

    def __enter__(self) -> PeakMemory:
        if self.kind == "cuda":
            torch.cuda.reset_peak_memory_stats(self.device)
        elif not _reset_rss_peak():
            self.kind = "rss_lifetime"
        return self

    def __exit__(self, *exc) -> None:
        if self.kind == "cuda":
            self.peak_mb = torch.cuda.max_memory_allocated(self.device) / (1024.0 * 1024.0)
        else:
            self.peak_mb = _rss_peak_mb()
