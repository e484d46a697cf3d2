"""How far a drawn ground-truth object is from the method's library: the Chamfer distance to
the best-aligned library exemplar of its category, relative to the object's size.

Both shapes are sampled on their surfaces (area-weighted) and centred on their sample
centroids. The library exemplar is then fitted to the object by a similarity transform
(rotation and one scale). Starting rotations: the 24 axis-aligned ones, each also turned
by 45 degrees about each axis, and the 24 that match the two shapes' principal axes; the
starts with the smallest Chamfer distance (on a subset of samples) are refined by
iterative closest points with symmetric correspondences and a least-squares similarity
(Umeyama) step for rotation, scale and shift; the smallest Chamfer distance wins.
The Chamfer distance is the mean of the two directed mean distances from one shape's
surface samples to the other's surface (in metres, in the object's frame; alignment ranks
fits by distances to dense samples, the final figure uses the exact surfaces) and is
divided by the object's longest bounding-box dimension.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

SAMPLES = 1000  # per shape, for the alignment
DENSE_SAMPLES = 12000  # per shape, the nearest points the final distance is measured to
ICP_ITERATIONS = 30
YAW_STEPS_DEG = (45.0,)  # extra turns about each axis beside the axis-aligned ones
REFINED_STARTS = 4  # starts (best by their first Chamfer distance) refined by ICP
RANKING_SAMPLES = 300  # samples per shape that rank the starts


def surface_samples(vertices: np.ndarray, faces: np.ndarray, count: int,
                    rng: np.random.Generator) -> np.ndarray:
    """(count, 3) points drawn uniformly by area on the triangles ``faces`` of ``vertices``."""
    tri = np.asarray(vertices, np.float64)[np.asarray(faces)]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    face = rng.choice(len(tri), size=count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[face]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def axis_rotations() -> list[np.ndarray]:
    """The 24 proper rotations that map coordinate axes onto coordinate axes."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            r = np.zeros((3, 3))
            r[np.arange(3), perm] = signs
            if np.linalg.det(r) > 0:
                out.append(r)
    return out


def _turn(axis: int, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    i, j = [k for k in range(3) if k != axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def candidate_rotations() -> list[np.ndarray]:
    """Starting rotations (96): the 24 axis-aligned ones, each also turned about each axis
    by ``YAW_STEPS_DEG``."""
    base = axis_rotations()
    turns = [_turn(axis, d) for axis in range(3) for d in YAW_STEPS_DEG]
    return base + [t @ r for r in base for t in turns]


def principal_rotations(target: np.ndarray, source: np.ndarray) -> list[np.ndarray]:
    """The 24 rotations taking the principal axes of centred ``source`` (M, 3) onto those of
    ``target`` (N, 3) in every axis-aligned correspondence (permutations and signs)."""
    def axes(points):
        frame = np.linalg.eigh(points.T @ points)[1]
        return frame * np.sign(np.linalg.det(frame))  # a proper frame

    et, es = axes(target), axes(source)
    return [et @ r @ es.T for r in axis_rotations()]


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, float]:
    """Rotation (3, 3) and scale minimising |s R src - dst| for centred (N, 3) pairs."""
    u, sigma, vt = np.linalg.svd(dst.T @ src)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.diag([1.0, 1.0, d])
    rot = u @ fix @ vt
    scale = float(np.trace(np.diag(sigma) @ fix) / max((src ** 2).sum(), 1e-12))
    return rot, scale


def chamfer(a: np.ndarray, b: np.ndarray, tree_a=None, tree_b=None) -> float:
    """Mean of the two directed mean nearest-point distances between (N, 3) and (M, 3)."""
    tree_a = tree_a or cKDTree(a)
    tree_b = tree_b or cKDTree(b)
    return 0.5 * float(tree_b.query(a)[0].mean() + tree_a.query(b)[0].mean())


def _icp(target, tree_t, source, rot, scale, shift, iterations):
    """Refine a similarity (rot, scale, shift) taking ``source`` onto ``target``."""
    for _ in range(iterations):
        moved = scale * source @ rot.T + shift
        to_target = tree_t.query(moved)[1]
        to_moved = cKDTree(moved).query(target)[1]
        src = np.concatenate([source, source[to_moved]])
        dst = np.concatenate([target[to_target], target])
        sc, dc = src.mean(0), dst.mean(0)
        rot, scale = _similarity(src - sc, dst - dc)
        shift = dc - scale * rot @ sc
    return rot, scale, shift


@dataclass(frozen=True)
class Fit:
    """A similarity taking a source shape onto a target: x -> scale * rot @ (x - source_centre)
    + shift + target_centre, and the Chamfer distance (metres) it leaves between the samples."""

    rot: np.ndarray
    scale: float
    shift: np.ndarray
    source_centre: np.ndarray
    target_centre: np.ndarray
    distance: float

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) source points moved onto the target."""
        return (self.scale * (points - self.source_centre) @ self.rot.T + self.shift
                + self.target_centre)


def fit_similarity(target: np.ndarray, source: np.ndarray, target_dense: np.ndarray,
                   source_dense: np.ndarray) -> Fit:
    """The similarity (see the module docstring) best taking ``source`` (M, 3) onto
    ``target`` (N, 3), both centred first. Alignment uses these sparse samples; the fit's
    distance runs from each shape's sparse samples to the other's dense samples
    (``*_dense``, (N', 3)), so sampling adds little to it."""
    centre_t, centre_s = target_dense.mean(0), source_dense.mean(0)
    target, target_dense = target - centre_t, target_dense - centre_t
    source, source_dense = source - centre_s, source_dense - centre_s
    tree_t = cKDTree(target)
    scale = np.sqrt((target ** 2).sum(1).mean() / (source ** 2).sum(1).mean())
    starts = candidate_rotations() + principal_rotations(target_dense, source_dense)
    few_t, few_s = target[:RANKING_SAMPLES], source[:RANKING_SAMPLES]  # random subsets
    tree_few = cKDTree(few_t)
    first = [chamfer(few_t, scale * few_s @ r.T, tree_a=tree_few) for r in starts]
    tree_dense = cKDTree(target_dense)
    best = None
    for k in np.argsort(first)[:REFINED_STARTS]:
        rot, s, shift = _icp(target, tree_t, source, starts[k], scale, np.zeros(3),
                             ICP_ITERATIONS)
        moved, moved_dense = s * source @ rot.T + shift, s * source_dense @ rot.T + shift
        distance = 0.5 * float(cKDTree(moved_dense).query(target)[0].mean()
                               + tree_dense.query(moved)[0].mean())
        if best is None or distance < best.distance:
            best = Fit(rot, float(s), shift, centre_s, centre_t, distance)
    return best


def surface_chamfer(mesh_a: trimesh.Trimesh, points_a: np.ndarray, mesh_b: trimesh.Trimesh,
                    points_b: np.ndarray) -> float:
    """Chamfer distance from surface samples to the other mesh's exact surface: the mean of
    the mean distances of ``points_a`` (N, 3) to ``mesh_b`` and ``points_b`` to ``mesh_a``."""
    to_b = trimesh.proximity.closest_point(mesh_b, points_a)[1]
    to_a = trimesh.proximity.closest_point(mesh_a, points_b)[1]
    return 0.5 * float(to_b.mean() + to_a.mean())


def exemplar_distance(exemplar, library, samples: int = SAMPLES, seed: int = 0) -> float:
    """Chamfer distance from ``exemplar`` to the best-aligned exemplar of its category in
    ``library`` (an ``ObjectLibrary``), divided by ``exemplar.longest_dimension``.

    Every library exemplar of the category is fitted (``fit_similarity``); the best fit's
    distance is then measured from surface samples to the exact surfaces."""
    rng = np.random.default_rng(seed)

    def sampled(ex):
        return (surface_samples(ex.vertices, ex.faces, samples, rng),
                surface_samples(ex.vertices, ex.faces, DENSE_SAMPLES, rng))

    target, target_dense = sampled(exemplar)
    fits = []
    for ex in library.exemplars(exemplar.category):
        source, source_dense = sampled(ex)
        fits.append((fit_similarity(target, source, target_dense, source_dense), ex, source))
    fit, ex, source = min(fits, key=lambda f: f[0].distance)
    moved = trimesh.Trimesh(fit.apply(np.asarray(ex.vertices, np.float64)), ex.faces,
                            process=False)
    distance = surface_chamfer(exemplar.to_trimesh(), target, moved, fit.apply(source))
    return distance / exemplar.longest_dimension
