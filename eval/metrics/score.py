"""Scoring one scene: candidate pairs, collision and depth-order metrics, ground-truth
metrics and the relative form (DESIGN.md §4).

Pairs and visible masks always come from the scene being scored (the detections the method
saw), also when a ground truth is given. A pair is scored for depth order only when both of
its instances carry a visible mask; collisions need only the meshes.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from eval.metrics.collision import DEFAULT_COL_TOL_M, DEFAULT_VOXEL_M, pair_collision
from eval.metrics.depth import pair_depth_order
from eval.metrics.ground_truth import SAME_LAYER_M, ground_truth_metrics
from eval.metrics.pairs import DEFAULT_BOX_EXPANSION, CandidatePair, candidate_pairs
from eval.metrics.raycast import RayMesh, depth_map
from eval.metrics.summary import METRIC_NAMES, relative_metrics
from recon.errors import input_error
from recon.scene import Scene


@dataclass(frozen=True)
class PairDetail:
    """Raw values of one candidate pair, for logging and other aggregations."""

    a: str
    b: str
    family: str  # "H" or "HO"
    collides: bool
    n_inside: int  # vertices of either mesh inside the other
    mean_pen_cm: float
    max_pen_cm: float
    volume_cm3: float
    contested: int | None  # contested pixels, both directions; None without both masks
    wrong: int | None

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SceneScore:
    """Flat metrics (every name of METRIC_NAMES; None when not available) and the pairs."""

    metrics: dict[str, float | None]
    pairs: tuple[PairDetail, ...]


def score_scene(scene: Scene, gt: Scene | None = None, init: Scene | None = None,
                col_tol: float = DEFAULT_COL_TOL_M, box_expansion: float = DEFAULT_BOX_EXPANSION,
                voxel: float = DEFAULT_VOXEL_M, same_layer_m: float = SAME_LAYER_M
                ) -> dict[str, float | None]:
    """Flat metric dict of ``scene``; see :func:`score_scene_detailed`."""
    return score_scene_detailed(scene, gt, init, col_tol, box_expansion, voxel,
                                same_layer_m).metrics


def score_scene_cached(scene: Scene, gt: Scene | None = None, init: Scene | None = None,
                       cache=None) -> dict[str, float | None]:
    """``score_scene(scene, gt, init)`` with each scoring kept in ``cache`` (a
    ``recon.cache.DiskCache``; None or disabled: computed): the scene with its ground truth,
    and the initialisation alone, each under a key of everything scoring reads (the camera,
    every instance's id, kind, category, vertices, faces, mask, box, score and meta, the
    same of the ground truth) and of the scoring code. The jobs of a sweep share one
    initialisation per scene, and ablations that leave a scene's result unchanged share its
    scoring: the same metrics as scoring again (floats through JSON, which round-trips them)."""
    metrics = _scored(scene, gt, cache)
    if init is not None:
        metrics.update(relative_metrics(metrics, _scored(init, None, cache)))
    return metrics


def _scored(scene: Scene, gt: Scene | None, cache) -> dict[str, float | None]:
    if cache is None or not cache.enabled:
        return score_scene(scene, gt)
    from recon.cache import content_key

    key = content_key("metrics", _scoring_code_version(), *_scene_parts(scene),
                      *(_scene_parts(gt) if gt is not None else ["no ground truth"]))
    data = cache.get_or_compute("metrics", key, lambda: {
        "metrics": np.array(json.dumps(score_scene(scene, gt)))})
    return json.loads(str(data["metrics"]))


def _scene_parts(scene: Scene) -> list:
    """Everything of a scene the metrics can read, as content_key parts (arrays at the top
    level, so that their bytes are hashed, not an elided repr)."""
    cam = scene.camera
    parts: list = [[cam.f, cam.cx, cam.cy, cam.width, cam.height], len(scene.instances)]
    for inst in scene.instances:
        parts += [inst.id, str(inst.kind), inst.category, np.asarray(inst.vertices),
                  np.asarray(inst.faces),
                  "no mask" if inst.mask is None else np.packbits(np.asarray(inst.mask)),
                  None if inst.mask is None else list(np.shape(inst.mask)),
                  None if inst.bbox is None else [float(v) for v in inst.bbox], inst.score]
        for name in sorted(inst.meta):
            value = inst.meta[name]
            parts += [name, value if isinstance(value, np.ndarray) else json.dumps(
                value, sort_keys=True, default=lambda v: np.asarray(v).tolist())]
    return parts


@functools.cache
def _scoring_code_version() -> str:
    """A hash of the sources scoring runs (this package's import closure, recon's scene)."""
    import recon.scene
    from recon.stage_cache import import_closure

    h = hashlib.sha256()
    for f in [*import_closure("eval.metrics.score"), Path(recon.scene.__file__)]:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def score_scene_detailed(scene: Scene, gt: Scene | None = None, init: Scene | None = None,
                         col_tol: float = DEFAULT_COL_TOL_M,
                         box_expansion: float = DEFAULT_BOX_EXPANSION,
                         voxel: float = DEFAULT_VOXEL_M, same_layer_m: float = SAME_LAYER_M
                         ) -> SceneScore:
    """Score ``scene``; with ``gt`` add the ground-truth metrics, with ``init`` (the same
    image before optimisation) the ``_init`` and ``_rel`` entries.

    ``col_tol`` (m): penetration depth above which a pair collides; ``box_expansion``: growth
    of the detection boxes for candidate pairs; ``voxel`` (m): cell size of the intersection
    volume grid; ``same_layer_m``: PCDR's same-layer threshold."""
    _check_scene(scene)
    pairs = candidate_pairs(scene, box_expansion)
    details = tuple(_score_pairs(scene, pairs, col_tol, voxel))
    metrics: dict[str, float | None] = dict.fromkeys(METRIC_NAMES)
    for family in ("H", "HO"):
        metrics.update(_family_metrics(family, [d for d in details if d.family == family]))
    if gt is not None:
        _check_scene(gt, "ground truth")
        metrics.update(ground_truth_metrics(scene, gt, same_layer_m))
    if init is not None:
        init_metrics = score_scene(init, col_tol=col_tol, box_expansion=box_expansion,
                                   voxel=voxel)
        metrics.update(relative_metrics(metrics, init_metrics))
    return SceneScore(metrics=metrics, pairs=details)


def _score_pairs(scene: Scene, pairs: list[CandidatePair], col_tol: float, voxel: float):
    ray_meshes: dict[str, RayMesh] = {}
    depths: dict[str, np.ndarray] = {}

    def ray_mesh(iid: str) -> RayMesh:
        if iid not in ray_meshes:
            inst = scene.get(iid)
            ray_meshes[iid] = RayMesh.from_arrays(inst.vertices, inst.faces)
        return ray_meshes[iid]

    def depth(iid: str) -> np.ndarray:
        if iid not in depths:
            depths[iid] = depth_map(ray_mesh(iid), scene.camera)
        return depths[iid]

    for pair in pairs:
        col = pair_collision(ray_mesh(pair.a), ray_mesh(pair.b), col_tol, voxel)
        mask_a, mask_b = scene.get(pair.a).mask, scene.get(pair.b).mask
        contested = wrong = None
        if mask_a is not None and mask_b is not None:
            order = pair_depth_order(mask_a, mask_b, depth(pair.a), depth(pair.b))
            contested, wrong = order.contested, order.wrong
        yield PairDetail(a=pair.a, b=pair.b, family=pair.family, collides=col.collides,
                         n_inside=col.n_inside, mean_pen_cm=100.0 * col.mean_depth_m,
                         max_pen_cm=100.0 * col.max_depth_m, volume_cm3=1e6 * col.volume_m3,
                         contested=contested, wrong=wrong)


def _family_metrics(family: str, details: list[PairDetail]) -> dict[str, float | None]:
    n = len(details)
    n_col = sum(d.collides for d in details)
    contested = sum(d.contested for d in details if d.contested is not None)
    wrong = sum(d.wrong for d in details if d.wrong is not None)
    return {
        f"E_{family}-col": 100.0 * n_col / n if n else None,
        f"E_{family}-depth": 100.0 * wrong / contested if contested else None,
        f"n_pairs_{family}": n,
        f"n_colliding_{family}": n_col,
        f"n_contested_{family}": contested,
        f"{family}-pen_cm": float(np.mean([d.mean_pen_cm for d in details])) if n else None,
        f"{family}-pen_max_cm": max(d.max_pen_cm for d in details) if n else None,
        f"{family}-vol_cm3": float(np.mean([d.volume_cm3 for d in details])) if n else None,
    }


def _check_scene(scene: Scene, source: str = "scene") -> None:
    """Shapes the metrics rely on, for scenes built in memory (read_scene checks files)."""
    shape = (scene.camera.height, scene.camera.width)
    for inst in scene.instances:
        where = f"{source} instance '{inst.id}'"
        vertices, faces = np.asarray(inst.vertices), np.asarray(inst.faces)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
            raise input_error(where, "vertices", vertices.shape, "a non-empty (V, 3) array")
        if not np.isfinite(vertices).all():
            raise input_error(where, "vertices", "non-finite values", "finite coordinates")
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise input_error(where, "faces", faces.shape, "a non-empty (F, 3) array")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise input_error(where, "faces", f"indices {faces.min()}..{faces.max()}",
                              f"vertex indices in 0..{len(vertices) - 1}")
        if inst.mask is not None and inst.mask.shape != shape:
            raise input_error(where, "mask", inst.mask.shape,
                              f"an (H, W) = {shape} mask, the camera's image size")
