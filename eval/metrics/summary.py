"""Metric names and descriptions, the relative form, averaging over images and a table.

A metric with nothing to measure is not available: ``None`` in Python, ``null`` in JSON,
never 0. Every name of :data:`METRIC_NAMES` is always present; the per-category names
``<metric>[<category>]`` (:data:`CATEGORY_DESCRIPTIONS`) only for the object categories a
ground-truth scene holds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

E_METRICS: tuple[str, ...] = ("E_H-col", "E_H-depth", "E_HO-col", "E_HO-depth")
DEGREE_METRICS: tuple[str, ...] = ("H-pen_cm", "H-vol_cm3", "HO-pen_cm", "HO-vol_cm3")
RELATIVE_METRICS: tuple[str, ...] = E_METRICS + DEGREE_METRICS
GROUND_TRUTH_METRICS: tuple[str, ...] = ("PCDR", "PCDR_H", "PCDR_HO", "trans_err_m",
                                         "trans_err_H_m", "trans_err_O_m", "rot_err_deg",
                                         "rot_err_sym_deg", "v2v_err_m", "v2v_err_H_m",
                                         "surf_err_O_m", "n_matched", "catastrophe_rate_H",
                                         "catastrophe_rate_O", "depth_rel_err_H",
                                         "depth_rel_err_O", "n_matched_H", "n_matched_O",
                                         "n_catastrophes_H", "n_catastrophes_O")

_BASE_DESCRIPTIONS: dict[str, str] = {
    "E_H-col": "% of candidate human-human pairs whose meshes interpenetrate (a vertex deeper "
               "than col_tol inside the other mesh)",
    "E_H-depth": "% of contested pixels of human-human pairs where the depth order contradicts "
                 "the visible masks",
    "E_HO-col": "% of candidate human-object pairs whose meshes interpenetrate",
    "E_HO-depth": "% of contested pixels of human-object pairs where the depth order "
                  "contradicts the visible masks",
    "n_pairs_H": "candidate human-human pairs (overlapping grown detection boxes)",
    "n_pairs_HO": "candidate human-object pairs",
    "n_colliding_H": "human-human pairs that interpenetrate",
    "n_colliding_HO": "human-object pairs that interpenetrate",
    "n_contested_H": "contested pixels of human-human pairs (both directions)",
    "n_contested_HO": "contested pixels of human-object pairs (both directions)",
    "H-pen_cm": "mean over human-human pairs of the mean depth (cm) of the vertices inside the "
                "other mesh (0 for a pair without any)",
    "H-pen_max_cm": "deepest vertex (cm) inside the other mesh over human-human pairs",
    "H-vol_cm3": "mean over human-human pairs of the intersection volume (cm³)",
    "HO-pen_cm": "mean over human-object pairs of the mean penetration depth (cm)",
    "HO-pen_max_cm": "deepest penetration (cm) over human-object pairs",
    "HO-vol_cm3": "mean over human-object pairs of the intersection volume (cm³)",
    "PCDR": "% of person-person and person-object pairs whose depth relation (closer, farther, "
            "same layer when |dz| < 0.2 m; centroid depth) matches the ground truth",
    "PCDR_H": "PCDR over person-person pairs",
    "PCDR_HO": "PCDR over person-object pairs",
    "trans_err_m": "mean distance (m) between predicted and ground-truth surface centroids",
    "trans_err_H_m": "translation error (m) of the humans",
    "trans_err_O_m": "translation error (m) of the objects",
    "rot_err_deg": "mean object rotation error (deg): Kabsch on corresponding vertices, else "
                   "meta.rotation",
    "rot_err_sym_deg": "rot_err_deg, the smallest over the ground truth's half-turn "
                       "self-symmetries (a racket turned about its long axis counts as right)",
    "v2v_err_m": "mean per-vertex distance (m) to the ground truth, camera frame, instances "
                 "with equal vertex counts",
    "v2v_err_H_m": "mean per-vertex distance (m) of the people to the ground truth",
    "surf_err_O_m": "mean symmetric point-to-surface distance (m) of the objects to the "
                    "ground-truth surfaces (meshes differ, so vertices do not correspond)",
    "n_matched": "instances matched to the ground truth (by id, else by mask IoU)",
    "catastrophe_rate_H": "% of matched people whose centroid is more than 0.5 m off",
    "catastrophe_rate_O": "% of matched objects whose centroid is more than 1 m, or more than "
                          "25 % of their true depth, off",
    "depth_rel_err_H": "mean over people of 100 |z_est - z_true| / z_true (%), centroid depths",
    "depth_rel_err_O": "mean over objects of 100 |z_est - z_true| / z_true (%), centroid depths",
    "n_matched_H": "people matched to the ground truth",
    "n_matched_O": "objects matched to the ground truth",
    "n_catastrophes_H": "matched people more than 0.5 m off",
    "n_catastrophes_O": "matched objects more than 1 m or 25 % of their true depth off",
}

# ``<metric>[<category>]``: the metric over the objects of one category (recon.categories).
CATEGORY_DESCRIPTIONS: dict[str, str] = {
    "trans_err_O_m[c]": "translation error (m) of the objects of category c",
    "depth_rel_err_O[c]": "depth_rel_err_O over the objects of category c",
    "catastrophe_rate_O[c]": "catastrophe_rate_O over the objects of category c",
    "n_catastrophes_O[c]": "n_catastrophes_O over the objects of category c",
    "n_matched_O[c]": "objects of category c matched to the ground truth",
}


def _extended_descriptions() -> dict[str, str]:
    table = dict(_BASE_DESCRIPTIONS)
    for key in RELATIVE_METRICS:
        table[f"{key}_init"] = f"{key} of the initial scene"
        table[f"{key}_rel"] = f"{key} as % of its value in the initial scene"
    return table


METRIC_DESCRIPTIONS: dict[str, str] = _extended_descriptions()
METRIC_NAMES: tuple[str, ...] = tuple(METRIC_DESCRIPTIONS)


def relative(value: float | None, init_value: float | None) -> float | None:
    """100 x value / init_value; None when either is None or init_value is 0."""
    if value is None or init_value is None or init_value == 0:
        return None
    return 100.0 * value / init_value


def relative_metrics(metrics: Mapping[str, float | None], init: Mapping[str, float | None]
                     ) -> dict[str, float | None]:
    """The ``<key>_init`` and ``<key>_rel`` entries of every metric in RELATIVE_METRICS."""
    out: dict[str, float | None] = {}
    for key in RELATIVE_METRICS:
        out[f"{key}_init"] = init.get(key)
        out[f"{key}_rel"] = relative(metrics.get(key), init.get(key))
    return out


def average_over_images(per_image: Iterable[Mapping[str, float | None]]
                        ) -> dict[str, float | None]:
    """Average per-image metric dicts.

    A metric is the mean over the images where it is available (None when it is available
    nowhere); counts (keys starting with ``n_``) are summed. Adds ``n_images`` and, for each
    averaged metric, ``n_images_<key>``: the number of images it was averaged over.
    """
    rows = list(per_image)
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    out: dict[str, float | None] = {"n_images": len(rows)}
    for key in keys:
        values = [row[key] for row in rows if row.get(key) is not None]
        if key.startswith("n_"):
            out[key] = sum(values) if values else None
            continue
        finite = [float(v) for v in values if math.isfinite(float(v))]
        out[key] = sum(finite) / len(finite) if finite else None
        out[f"n_images_{key}"] = len(finite)
    return out


def format_table(metrics: Mapping[str, float | None]) -> str:
    """A readable two-column table; 'n/a' where a metric is not available."""
    width = max((len(k) for k in metrics), default=0)
    lines = []
    for key, value in metrics.items():
        if value is None:
            shown = "n/a"
        elif isinstance(value, int) or float(value).is_integer() and key.startswith("n_"):
            shown = f"{int(value)}"
        else:
            shown = f"{value:.3f}"
        lines.append(f"{key:<{width}}  {shown:>12}")
    return "\n".join(lines)
