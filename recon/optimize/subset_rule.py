"""Which occluder subset's fit wins: the paper's rule (the lowest L_occ-sil) or ours' extra
``iou_subset`` (the best soft IoU of each fit with its own target on eta's pixels).

The paper's rule compares sums over different targets: the plain candidate's eta ignores
the occluded pixels, so it has fewer pixels to explain and usually wins even when an
inpainted target recovered the hidden part. The IoU is a ratio, so a larger recovered
target is not penalised for its size (measured on synth-v2's occluded kind:
``benchmarks/occlusion.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from recon.errors import ReconError

if TYPE_CHECKING:
    from recon.optimize.objects import FitResult

SUBSET_RULES = ("loss", "iou")


def better(a: FitResult, b: FitResult, rule: str) -> bool:
    """Whether fit ``a`` beats fit ``b`` by ``rule``."""
    if rule == "iou":
        return a.iou > b.iou or (a.iou == b.iou and a.loss < b.loss)
    return a.loss < b.loss


def choose_fit(fits: list[FitResult], rule: str) -> FitResult:
    """The winning fit by ``rule`` (the first of equals)."""
    if rule not in SUBSET_RULES:
        raise ReconError(f"subset_rule '{rule}': expected one of {', '.join(SUBSET_RULES)}")
    best = fits[0]
    for result in fits[1:]:
        if better(result, best, rule):
            best = result
    return best
