"""Per-instance placement errors that a mean over scenes hides: catastrophes, depth error
relative to the true depth, and the objects' errors per category.

A few far-off instances carry a mean over scenes (one object 9.5 m off outweighs twenty
placed within 0.3 m), so each scene also reports:

- ``catastrophe_rate_O`` (%): objects whose centroid is more than ``CATASTROPHE_O_M`` (1 m)
  OR more than ``CATASTROPHE_O_REL`` (25 %) of their true depth off (3D centroid distance);
  ``catastrophe_rate_H`` (%): people whose centroid is more than ``CATASTROPHE_H_M``
  (0.5 m) off. The counts ``n_catastrophes_<H|O>`` and ``n_matched_<H|O>`` travel with them,
  so a sweep pools them into a share of all instances (not a mean of per-scene shares).
- ``depth_rel_err_<H|O>`` (%): mean over instances of 100 |z_est - z_true| / z_true, the
  centroids' depths in the camera frame.
- per object category ``c`` of :data:`recon.categories.OBJECT_CATEGORIES`, for the
  categories the scene holds: ``trans_err_O_m[c]``, ``depth_rel_err_O[c]``,
  ``catastrophe_rate_O[c]``, ``n_catastrophes_O[c]``, ``n_matched_O[c]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from recon.categories import OBJECT_CATEGORIES

CATASTROPHE_O_M = 1.0  # an object this far off (m) is a catastrophe ...
CATASTROPHE_O_REL = 0.25  # ... and so is one off by more than this share of its true depth
CATASTROPHE_H_M = 0.5  # a person this far off (m) is a catastrophe

FAMILY = {"human": "H", "object": "O"}
ROBUST_METRICS: tuple[str, ...] = ("catastrophe_rate_H", "catastrophe_rate_O",
                                   "depth_rel_err_H", "depth_rel_err_O", "n_matched_H",
                                   "n_matched_O", "n_catastrophes_H", "n_catastrophes_O")
CATEGORY_METRICS: tuple[str, ...] = ("trans_err_O_m", "depth_rel_err_O", "catastrophe_rate_O",
                                     "n_catastrophes_O", "n_matched_O")


def per_category(metric: str, category: str) -> str:
    """The name of ``metric`` restricted to the objects of ``category``: ``metric[category]``."""
    return f"{metric}[{category}]"


def split_category(name: str) -> tuple[str, str | None]:
    """``trans_err_O_m[bench]`` -> (``trans_err_O_m``, ``bench``); a plain name -> (name, None)."""
    if name.endswith("]") and "[" in name:
        base, _, category = name[:-1].partition("[")
        return base, category
    return name, None


@dataclass(frozen=True)
class InstanceError:
    """One matched instance: its kind and category, centroid distance (m) and true and
    estimated centroid depths (m, camera z)."""

    kind: str  # human | object
    category: str
    distance_m: float
    z_true: float
    z_est: float

    @property
    def depth_rel(self) -> float | None:
        """|z_est - z_true| / z_true; None when the true depth is not in front of the camera."""
        return abs(self.z_est - self.z_true) / self.z_true if self.z_true > 0 else None

    @property
    def catastrophe(self) -> bool:
        if self.kind == "human":
            return self.distance_m > CATASTROPHE_H_M
        relative = self.z_true > 0 and self.distance_m > CATASTROPHE_O_REL * self.z_true
        return self.distance_m > CATASTROPHE_O_M or relative


def is_catastrophe(kind: str, distance_m: float, z_true: float) -> bool:
    """Whether an instance of ``kind`` ``distance_m`` off at true depth ``z_true`` is one."""
    return InstanceError(kind, "", distance_m, z_true, z_true).catastrophe


def _family(errors: Sequence[InstanceError]) -> dict[str, float | None]:
    n = len(errors)
    bad = sum(e.catastrophe for e in errors)
    rel = [e.depth_rel for e in errors if e.depth_rel is not None]
    return {"catastrophe_rate": 100.0 * bad / n if n else None,
            "depth_rel_err": 100.0 * float(np.mean(rel)) if rel else None,
            "n_matched": n, "n_catastrophes": bad}


def robust_metrics(errors: Sequence[InstanceError]) -> dict[str, float | None]:
    """The scene's catastrophe rates, relative depth errors, counts and per-category block."""
    out: dict[str, float | None] = {}
    for kind, family in FAMILY.items():
        part = _family([e for e in errors if e.kind == kind])
        out.update({f"{k}_{family}": v for k, v in part.items()})
    for category in OBJECT_CATEGORIES:
        members = [e for e in errors if e.kind == "object" and e.category == category]
        if not members:
            continue
        part = _family(members)
        out[per_category("trans_err_O_m", category)] = float(
            np.mean([e.distance_m for e in members]))
        out.update({per_category(f"{k}_O", category): v for k, v in part.items()})
    return out
