"""Ours' depth search (extra ``depth_search``): before the joint stage's gradient steps, each
instance slides along its viewing rays — people by their scale about the camera centre,
objects by translation and scale times k, which leaves its projection unchanged — to one of
``candidates`` factors k, log-spaced over exp(+-range); people then objects, one at a time,
the others where they are. Gradient steps cannot take one instance through another (the
collision term walls it off), so an initialisation on the wrong side would stay there.

The search is for depth order only: an instance moves only to a k whose depth term is at
most half the one where it is, and among those to the one with the lowest joint loss; when
nothing is out of order, no k qualifies or none lowers the loss, it stays.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import Tensor

from recon.optimize.state import ObjectFit, Person


def search_depths(people: list[Person], objects: list[ObjectFit],
                  terms: Callable[[], dict[str, Tensor]], candidates: int, range_: float
                  ) -> dict[str, float]:
    """Slide each of ``people`` then ``objects`` in place; ``terms()``: the weighted joint
    terms of the instances where they are now. Returns the chosen factor per instance id."""
    factors = torch.exp(torch.linspace(-range_, range_, candidates)).tolist()
    chosen: dict[str, float] = {}

    def evaluate() -> tuple[float, float]:
        now = terms()
        total = float(sum(float(v) for v in now.values()))
        return total, float(now["depth"]) if "depth" in now else 0.0

    def person_slider(p: Person):
        log_s = p.log_s.clone()

        def slide(k: float) -> None:
            p.log_s = log_s + math.log(k)
        return slide

    def object_slider(o: ObjectFit):
        uvl, log_s = o.pose.uvl.clone(), o.pose.log_s.clone()
        step = torch.tensor([0.0, 0.0, 1.0], dtype=uvl.dtype, device=uvl.device)

        def slide(k: float) -> None:
            o.pose.uvl = uvl + math.log(k) * step
            o.pose.log_s = log_s + math.log(k)
        return slide

    movers = ([(p.id, person_slider(p)) for p in people]
              + [(o.id, object_slider(o)) for o in objects])
    with torch.no_grad():
        for instance_id, slide in movers:
            total_1, order_1 = evaluate()
            best = (total_1, 1.0)
            for k in factors if order_1 > 0 else ():  # nothing out of order: stay
                slide(k)
                total, order = evaluate()
                if order <= 0.5 * order_1 and total < best[0]:
                    best = (total, k)
            slide(best[1])
            chosen[instance_id] = best[1]
    return chosen
