"""Ground-truth metrics (DESIGN.md §4): PCDR, centroid translation error, object rotation
error and mean per-vertex error, all in the camera frame.

Matching: an instance is matched to the ground-truth instance with the same id and kind;
the instances left over are matched one-to-one to left-over ground-truth instances of the
same kind by visible-mask IoU (optimal assignment, IoU at least ``MIN_MATCH_IOU``).
Unmatched instances take no part in these metrics.

Rotation error of an object: when the two meshes have the same vertex count, the rotation
that best aligns the centred predicted vertices to the centred ground-truth vertices (Kabsch,
vertices taken as corresponding); otherwise the angle between ``meta["rotation"]`` (a 3x3
list, object to camera) of both instances when both carry one; otherwise not available.

Object surface error (``surf_err_O_m``): the predicted and ground-truth objects are in general
different meshes (synth-v2's objects are held-out shapes, the method fits library exemplars),
so vertices do not correspond; the error is the mean distance from points sampled on each
surface to the other surface, averaged over both directions (a symmetric Chamfer distance in
metres, camera frame). ``v2v_err_H_m`` is the per-vertex error of the people alone.

Symmetry-aware rotation error (``rot_err_sym_deg``): many objects look the same after a
half-turn (a racket or a bat about its long axis, a skateboard about its vertical axis), so
an image cannot tell such poses apart and ``rot_err_deg`` reads ~180 deg for them. The
ground-truth mesh's self-symmetries are found among the half-turns about its principal axes
(accepted when the turned vertices lie within ``SYMMETRY_TOL`` of the longest extent of the
mesh, mean nearest-vertex distance); the error is the smallest over the ground-truth pose and
its symmetric equivalents.

Catastrophe rates, depth errors relative to the true depth and the objects' errors per
category: :mod:`eval.metrics.catastrophes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from eval.metrics.catastrophes import InstanceError, robust_metrics
from recon.errors import ReconError, input_error
from recon.scene import Instance, Scene

SAME_LAYER_M = 0.2  # BEV: two instances share a depth layer when |dz| < 0.2 m
SYMMETRY_TOL = 0.02  # of the longest extent: a half-turn maps the mesh onto itself
MIN_MATCH_IOU = 0.5


@dataclass(frozen=True)
class Match:
    pred: Instance
    gt: Instance


def match_instances(scene: Scene, gt: Scene) -> list[Match]:
    """Pairs (predicted, ground-truth instance): by id first, then by visible-mask IoU."""
    by_id = {g.id: g for g in gt.instances}
    matches, unmatched = [], []
    for inst in scene.instances:
        g = by_id.get(inst.id)
        if g is not None and g.kind == inst.kind:
            matches.append(Match(inst, g))
        else:
            unmatched.append(inst)
    taken = {m.gt.id for m in matches}
    rest = [g for g in gt.instances if g.id not in taken]
    if unmatched and rest:
        iou = np.array([[_mask_iou(p, g) if p.kind == g.kind else 0.0 for g in rest]
                        for p in unmatched])  # (n_pred, n_gt)
        rows, cols = linear_sum_assignment(-iou)
        matches += [Match(unmatched[r], rest[c]) for r, c in zip(rows, cols, strict=True)
                    if iou[r, c] >= MIN_MATCH_IOU]
    return matches


def _mask_iou(p: Instance, g: Instance) -> float:
    if p.mask is None or g.mask is None or p.mask.shape != g.mask.shape:
        return 0.0
    union = np.logical_or(p.mask, g.mask).sum()
    return float(np.logical_and(p.mask, g.mask).sum() / union) if union else 0.0


def surface_centroid(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3,) area-weighted centroid of the surface (independent of the mesh's resolution);
    the vertex mean for a mesh of zero area."""
    tri = np.asarray(vertices, dtype=np.float64)[faces]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if area.sum() <= 0:
        return np.asarray(vertices, dtype=np.float64).mean(axis=0)
    return (area[:, None] * tri.mean(axis=1)).sum(axis=0) / area.sum()


def depth_relation(z_a: float, z_b: float, same_layer_m: float = SAME_LAYER_M) -> int:
    """-1 when a is closer than b, +1 when farther, 0 when in the same layer."""
    dz = z_a - z_b
    if abs(dz) < same_layer_m:
        return 0
    return -1 if dz < 0 else 1


def kabsch_rotation(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3, 3) rotation R minimising sum |R (s - mean s) - (t - mean t)|² over (N, 3) points."""
    p = source - source.mean(axis=0)
    q = target - target.mean(axis=0)
    u, _, vt = np.linalg.svd(p.T @ q)  # p.T @ q: (3, 3)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def rotation_angle_deg(rotation: np.ndarray) -> float:
    """Angle (degrees) of a 3x3 rotation matrix."""
    cos = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)))


def object_rotation_error(pred: Instance, gt: Instance, symmetric: bool = False
                          ) -> float | None:
    """Rotation error (degrees) of an object; see the module docstring for the rule. With
    ``symmetric``, the smallest error over the ground truth's self-symmetries."""
    turns = self_symmetries(gt.vertices) if symmetric else [np.eye(3)]
    if len(pred.vertices) == len(gt.vertices):
        p = np.asarray(pred.vertices, np.float64)
        g = np.asarray(gt.vertices, np.float64)
        g = g - g.mean(0)
        return min(rotation_angle_deg(kabsch_rotation(p, g @ s.T)) for s in turns)
    if "rotation" in pred.meta and "rotation" in gt.meta:
        r_pred, r_gt = _meta_rotation(pred), _meta_rotation(gt)
        return min(rotation_angle_deg(r_pred @ (s @ r_gt).T) for s in turns)
    return None


def self_symmetries(vertices: np.ndarray, tol: float = SYMMETRY_TOL) -> list[np.ndarray]:
    """The identity and each half-turn about a principal axis of ``vertices`` (V, 3) (about
    their mean) that maps them onto themselves: mean distance from each turned vertex to the
    nearest vertex at most ``tol`` times the longest extent. Rotations in the vertices' frame."""
    from scipy.spatial import cKDTree

    x = np.asarray(vertices, np.float64)
    x = x - x.mean(0)
    extent = float(np.ptp(x, axis=0).max()) if len(x) else 0.0
    out = [np.eye(3)]
    if extent <= 0:
        return out
    tree = cKDTree(x)
    _, axes = np.linalg.eigh(x.T @ x)
    for a in axes.T:
        turn = 2.0 * np.outer(a, a) - np.eye(3)
        if tree.query(x @ turn.T)[0].mean() <= tol * extent:
            out.append(turn)
    return out


def _meta_rotation(inst: Instance) -> np.ndarray:
    value = inst.meta["rotation"]
    try:
        r = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        r = None
    if r is None or r.shape != (3, 3) or not np.isfinite(r).all():
        raise input_error(f"instance '{inst.id}'", "meta.rotation", value,
                          "a 3x3 list of finite numbers")
    return r


SURFACE_SAMPLES = 1000


def surface_error(a: Instance, b: Instance, samples: int = SURFACE_SAMPLES) -> float:
    """Symmetric mean point-to-surface distance (m) between the meshes of ``a`` and ``b``;
    the surface samples are seeded, so the value is deterministic."""
    import trimesh

    meshes = [trimesh.Trimesh(np.asarray(i.vertices, np.float64), np.asarray(i.faces),
                              process=False) for i in (a, b)]
    total = 0.0
    for k, (src, dst) in enumerate(((meshes[0], meshes[1]), (meshes[1], meshes[0]))):
        points, _ = trimesh.sample.sample_surface(src, samples, seed=k)
        _, dist, _ = trimesh.proximity.closest_point(dst, points)
        total += float(np.mean(dist))
    return total / 2


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def ground_truth_metrics(scene: Scene, gt: Scene, same_layer_m: float = SAME_LAYER_M
                         ) -> dict[str, float | None]:
    """PCDR (%, overall and per family), translation errors (m), rotation error (deg),
    per-vertex error (m), the number of matched instances, and the catastrophe rates,
    relative depth errors and per-category block of :mod:`eval.metrics.catastrophes`."""
    size, gt_size = (scene.camera.width, scene.camera.height), (gt.camera.width,
                                                               gt.camera.height)
    if size != gt_size:
        raise ReconError(f"ground truth: image size {gt_size[0]}x{gt_size[1]}; expected "
                         f"{size[0]}x{size[1]}, the size of the evaluated scene")
    matches = match_instances(scene, gt)
    cen_pred = [surface_centroid(m.pred.vertices, m.pred.faces) for m in matches]
    cen_gt = [surface_centroid(m.gt.vertices, m.gt.faces) for m in matches]
    correct: dict[str, list[float]] = {"H": [], "HO": []}
    for i, mi in enumerate(matches):
        for j in range(i + 1, len(matches)):
            kinds = {mi.pred.kind, matches[j].pred.kind}
            if "human" not in kinds:
                continue
            family = "H" if kinds == {"human"} else "HO"
            same = (depth_relation(cen_pred[i][2], cen_pred[j][2], same_layer_m)
                    == depth_relation(cen_gt[i][2], cen_gt[j][2], same_layer_m))
            correct[family].append(100.0 * same)
    trans = {"human": [], "object": []}
    v2v, v2v_h, rot, rot_sym, surf, errors = [], [], [], [], [], []
    for m, cp, cg in zip(matches, cen_pred, cen_gt, strict=True):
        trans[m.pred.kind].append(float(np.linalg.norm(cp - cg)))
        errors.append(InstanceError(m.pred.kind, m.gt.category, trans[m.pred.kind][-1],
                                    float(cg[2]), float(cp[2])))
        if len(m.pred.vertices) == len(m.gt.vertices):
            diff = np.asarray(m.pred.vertices, np.float64) - np.asarray(m.gt.vertices, np.float64)
            v2v.append(float(np.linalg.norm(diff, axis=1).mean()))
            if m.pred.kind == "human":
                v2v_h.append(v2v[-1])
        if m.pred.kind == "object":
            surf.append(surface_error(m.pred, m.gt))
            err = object_rotation_error(m.pred, m.gt)
            if err is not None:
                rot.append(err)
                rot_sym.append(object_rotation_error(m.pred, m.gt, symmetric=True))
    return {
        "PCDR": _mean(correct["H"] + correct["HO"]),
        "PCDR_H": _mean(correct["H"]),
        "PCDR_HO": _mean(correct["HO"]),
        "trans_err_m": _mean(trans["human"] + trans["object"]),
        "trans_err_H_m": _mean(trans["human"]),
        "trans_err_O_m": _mean(trans["object"]),
        "rot_err_deg": _mean(rot),
        "rot_err_sym_deg": _mean(rot_sym),
        "v2v_err_m": _mean(v2v),
        "v2v_err_H_m": _mean(v2v_h),
        "surf_err_O_m": _mean(surf),
        "n_matched": len(matches),
        **robust_metrics(errors),
    }
