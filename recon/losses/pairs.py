"""Which ordered pairs of instances a pairwise loss may penalise."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from recon.errors import input_error


def kind_pair_mask(kinds: Sequence[str], first: str, second: str,
                   device: torch.device | str | None = None) -> torch.Tensor:
    """(N, N) bool, True at (i, j), i != j, where {kinds[i], kinds[j]} == {first, second}.

    ``kind_pair_mask(kinds, "human", "human")`` selects the human-human pairs and
    ``kind_pair_mask(kinds, "human", "object")`` the human-object pairs in both orders.
    """
    for name, k in (("first", first), ("second", second)):
        if k not in ("human", "object"):
            raise input_error(None, name, k, "'human' or 'object'")
    bad = [k for k in kinds if k not in ("human", "object")]
    if bad:
        raise input_error(None, "kinds", bad[0], "'human' or 'object' for every instance")
    a = torch.tensor([k == first for k in kinds], dtype=torch.bool, device=device)
    b = torch.tensor([k == second for k in kinds], dtype=torch.bool, device=device)
    mask = (a[:, None] & b[None, :]) | (b[:, None] & a[None, :])
    return mask & ~torch.eye(len(kinds), dtype=torch.bool, device=device)
