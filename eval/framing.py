"""Which instances a side or top view frames: those that matter, not one far-off outlier.

A view fitted around every vertex of a scene with one object 30 m off shows the rest as dots.
The framing holds every instance whose centre lies within :data:`FRAME_REACH` times the
instances' median distance from their median centre (never less than :data:`FRAME_MIN_M`,
never more than :data:`FRAME_MAX_M` or :data:`FRAME_DEPTH_SHARE` of their median depth,
whichever is larger: a photo's far-off figures would make the rest dots);
the others are left out and named by the picture that leaves them out.
"""

from __future__ import annotations

import numpy as np

from recon.scene import Scene

FRAME_REACH = 3.0  # times the median distance of the instances from their median centre
FRAME_MIN_M = 2.5  # the framed radius is never smaller (metres)
FRAME_MAX_M = 8.0  # ... and never larger than this or FRAME_DEPTH_SHARE x the median depth
FRAME_DEPTH_SHARE = 0.5


def framed_instances(states: dict[str, Scene]) -> dict[str, list[int]]:
    """state -> indices of the instances inside the shared framing (see the module doc)."""
    centres = {st: [np.asarray(i.vertices, np.float64).mean(0) for i in sc.instances]
               for st, sc in states.items()}
    every = np.array([c for cs in centres.values() for c in cs]).reshape(-1, 3)
    if len(every) == 0:
        return {st: [] for st in states}
    middle = np.median(every, axis=0)
    spread = float(np.median(np.linalg.norm(every - middle, axis=1)))
    cap = max(FRAME_MAX_M, FRAME_DEPTH_SHARE * float(np.median(every[:, 2])))
    reach = min(cap, max(FRAME_MIN_M, FRAME_REACH * spread))
    return {st: [k for k, c in enumerate(cs) if np.linalg.norm(c - middle) <= reach]
            for st, cs in centres.items()}
