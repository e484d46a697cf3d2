"""People without a regressor: anny from a pose preset fitted to each person's mask and box.

The weakest of the initialisations (``recon-prepare`` says so in its log and prepare.json):
a silhouette fixes neither the body shape (average phenotype) nor the limbs (a few presets),
and front and back look alike (only yaws facing the camera's half are tried).

For each preset P (``recon.bodies.poses``) and global rotation R = R_z(roll) R_y(yaw), the
posed proxy mesh (body frame, metres) is drawn under the weak-perspective camera of
``recon-humans/1``: ``u = sigma * x + u0``, ``v = sigma * y + v0`` for x = R v, with
``tx = (u0 - cx) / sigma`` and ``ty = (v0 - cy) / sigma`` (depth f / sigma). The score is
the IoU of that silhouette with the person's mask inside a window around the box (the box
grown by ``window`` per side, clipped to the photo, so a person cut by the border is fitted
by the part in view), on a grid of at most ``work_side`` pixels. Starts: sigma from the box
height or width, the body centred, top- or bottom-aligned in the box; where the box meets the
photo's top or bottom edge (a person cut by the frame: legs without the body, a body without
legs) also larger bodies (1.5, 2 and 3 times the box's height) aligned to the box's edge in
view, running on out of the picture; the best starts are refined by a coordinate search over
(log sigma, u0, v0, yaw, roll) with halving steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from recon.inputs.humans_json import HumanInit, WeakPerspective
from recon.scene import Camera

WEAKEST_NOTE = ("silhouette fit of a pose preset: the weakest initialisation (average body "
                "shape, coarse pose); give a regressor's output with --humans for better")


@dataclass(frozen=True)
class SilhouetteSettings:
    presets: tuple[str, ...] = ("standing", "walking", "sitting", "holding", "riding")
    yaws_deg: tuple[float, ...] = (-90.0, -45.0, 0.0, 45.0, 90.0)
    window: float = 0.5  # the comparison window: the box grown by this fraction per side
    work_side: int = 128  # long side of the comparison grid in pixels
    refined: int = 3  # best (preset, yaw) starts refined by the coordinate search
    rounds: int = 30  # coordinate-search rounds per refined start
    yaw_prior: float = 0.01  # IoU given up per 90 degrees of yaw (front is the default)
    cut_scales: tuple[float, ...] = (1.5, 2.0, 3.0)  # bodies larger than a cut box, in view
    cut_margin: float = 1.0  # pixels: a box edge this close to the photo's edge is cut


@dataclass(frozen=True)
class PlacementFit:
    iou: float
    preset: int
    params: tuple[float, float, float, float, float]  # log sigma, u0, v0, yaw, roll (rad)


def rotation(yaw: float, roll: float) -> np.ndarray:
    """(3, 3) R_z(roll) @ R_y(yaw), camera axes (y down: yaw turns about the body's up)."""
    cy, sy, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(roll), math.sin(roll)
    r_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    r_z = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return r_z @ r_y


def rotvec(matrix: np.ndarray) -> tuple[float, float, float]:
    from scipy.spatial.transform import Rotation

    return tuple(float(v) for v in Rotation.from_matrix(matrix).as_rotvec())


class Silhouettes:
    """Draws posed proxies into the comparison grid of one person's window."""

    def __init__(self, verts: np.ndarray, faces: np.ndarray, mask: np.ndarray,
                 box: tuple[float, float, float, float], settings: SilhouetteSettings):
        import cv2

        h, w = mask.shape
        x0, y0, x1, y1 = box
        gx, gy = settings.window * (x1 - x0), settings.window * (y1 - y0)
        self.wx0, self.wy0 = max(int(x0 - gx), 0), max(int(y0 - gy), 0)
        wx1, wy1 = min(int(math.ceil(x1 + gx)), w), min(int(math.ceil(y1 + gy)), h)
        self.scale = settings.work_side / max(wx1 - self.wx0, wy1 - self.wy0)
        self.size = (max(round((wx1 - self.wx0) * self.scale), 1),
                     max(round((wy1 - self.wy0) * self.scale), 1))
        window = mask[self.wy0:wy1, self.wx0:wx1].astype(np.float32)
        self.target = cv2.resize(window, self.size, interpolation=cv2.INTER_AREA) > 0.5
        self.verts, self.faces = verts, faces  # (P, Vp, 3), (Fp, 3)

    def project(self, preset: int, params) -> tuple[np.ndarray, np.ndarray]:
        """(Vp, 2) image pixels of the posed, rotated proxy and its (Fp,) front faces."""
        log_s, u0, v0, yaw, roll = params
        x = self.verts[preset] @ rotation(yaw, roll).T  # (Vp, 3)
        sigma = math.exp(log_s)
        a, b, c = (x[self.faces[:, k]] for k in range(3))  # (Fp, 3) each
        front = np.cross(b - a, c - a)[:, 2] < 0  # outward normals towards the camera (-z)
        return np.stack([sigma * x[:, 0] + u0, sigma * x[:, 1] + v0], axis=1), front

    def draw(self, preset: int, params) -> np.ndarray:
        """(h, w) bool silhouette on the comparison grid. The front faces of a closed mesh
        cover its whole silhouette, so only they are drawn, one by one (``cv2.fillPoly``
        given several polygons fills their overlaps by the even-odd rule, leaving holes)."""
        import cv2

        uv, front = self.project(preset, params)
        grid = (uv - (self.wx0, self.wy0)) * self.scale * 8.0  # 3 bits of sub-pixel shift
        tris = np.round(grid[self.faces[front]]).astype(np.int32)  # (Ff, 3, 2)
        drawn = np.zeros(self.size[::-1], np.uint8)
        for tri in tris:
            cv2.fillConvexPoly(drawn, tri, 1, lineType=cv2.LINE_8, shift=3)
        return drawn.astype(bool)

    def iou(self, preset: int, params) -> float:
        drawn = self.draw(preset, params)
        union = (drawn | self.target).sum()
        return float((drawn & self.target).sum() / union) if union else 0.0


def cut_edges(box, image_shape: tuple[int, int], margin: float = 1.0) -> tuple[str, ...]:
    """The photo's edges that ``box`` (x0, y0, x1, y1) meets, of "top", "bottom", "left",
    "right": where the person runs on out of the picture."""
    h, w = image_shape
    x0, y0, x1, y1 = box
    return tuple(name for name, cut in (("top", y0 <= margin), ("bottom", y1 >= h - margin),
                                        ("left", x0 <= margin), ("right", x1 >= w - margin))
                 if cut)


def _starts(sil: Silhouettes, box, preset: int, yaw: float, cut: tuple[str, ...] = (),
            cut_scales: tuple[float, ...] = ()) -> list[tuple]:
    x = sil.verts[preset] @ rotation(yaw, 0.0).T
    lo, hi = x.min(axis=0), x.max(axis=0)
    x0, y0, x1, y1 = box
    out = []
    for sigma in ((y1 - y0) / (hi[1] - lo[1]), (x1 - x0) / (hi[0] - lo[0])):
        u0 = 0.5 * (x0 + x1) - sigma * 0.5 * (lo[0] + hi[0])
        for v0 in (0.5 * (y0 + y1) - sigma * 0.5 * (lo[1] + hi[1]), y0 - sigma * lo[1],
                   y1 - sigma * hi[1]):
            out.append((math.log(sigma), u0, v0, yaw, 0.0))
    # Cut by the frame's top (bottom): the body's feet (head) at the box's edge in view, the
    # rest of a larger body beyond the picture.
    for edge in ("top", "bottom"):
        if edge not in cut or ("bottom" if edge == "top" else "top") in cut:
            continue
        for k in cut_scales:
            sigma = k * (y1 - y0) / (hi[1] - lo[1])
            u0 = 0.5 * (x0 + x1) - sigma * 0.5 * (lo[0] + hi[0])
            v0 = y1 - sigma * hi[1] if edge == "top" else y0 - sigma * lo[1]
            out.append((math.log(sigma), u0, v0, yaw, 0.0))
    return out


def placement_score(sil: Silhouettes, preset: int, params, settings: SilhouetteSettings) -> float:
    return sil.iou(preset, params) - settings.yaw_prior * abs(params[3]) / (math.pi / 2)


def refine_placement(sil: Silhouettes, fit: PlacementFit, box, settings: SilhouetteSettings,
                     free: tuple[int, ...] = (0, 1, 2, 3, 4)) -> PlacementFit:
    """The coordinate search from ``fit`` over the parameters ``free`` (indices into
    (log sigma, u0, v0, yaw, roll)) with halving steps; ``fit.iou`` is its start's score."""
    steps = [0.1, 0.05 * (box[2] - box[0]), 0.05 * (box[3] - box[1]), math.radians(15),
             math.radians(8)]
    best, params = fit.iou, list(fit.params)
    for _ in range(settings.rounds):
        improved = False
        for k in free:
            for sign in (1.0, -1.0):
                trial = list(params)
                trial[k] += sign * steps[k]
                score = placement_score(sil, fit.preset, trial, settings)
                if score > best:
                    best, params, improved = score, trial, True
                    break
        if not improved:
            steps = [s / 2 for s in steps]
            if steps[1] < 0.5 / sil.scale and steps[3] < math.radians(1):
                break
    return PlacementFit(best, fit.preset, tuple(params))


def fit_silhouette(model, mask: np.ndarray, box: tuple[float, float, float, float],
                   camera: Camera, human_id: str, score: float | None = None,
                   settings: SilhouetteSettings = SilhouetteSettings()) -> HumanInit:
    """The person of ``mask`` ((H, W) bool) and ``box`` (x0, y0, x1, y1) as a HumanInit of
    ``model`` (anny), placed under ``camera``'s weak-perspective reading (depth f / sigma)."""
    from recon.bodies import BodyParams, pose_preset

    poses = [pose_preset(name) for name in settings.presets]
    names = model.phenotype_names
    with torch.no_grad():
        pose = torch.cat([model.pose_from_dict(p) for p in poses])
        posed = model.articulate(BodyParams(pose=pose), full=False, proxy=True)
    verts = posed.proxy_vertices.cpu().numpy().astype(np.float64)  # (P, Vp, 3)
    sil = Silhouettes(verts, model.proxy_faces.cpu().numpy(), mask, box, settings)
    cut = cut_edges(box, mask.shape, settings.cut_margin)
    fits = []
    for p in range(len(poses)):
        for yaw in settings.yaws_deg:
            for start in _starts(sil, box, p, math.radians(yaw), cut, settings.cut_scales):
                fits.append(PlacementFit(placement_score(sil, p, start, settings), p, start))
    fits.sort(key=lambda f: -f.iou)
    seen, chosen = set(), []
    for f in fits:  # the best start of each of the best (preset, yaw) pairs
        if (f.preset, f.params[3]) not in seen and len(chosen) < settings.refined:
            seen.add((f.preset, f.params[3]))
            chosen.append(f)
    best = max((refine_placement(sil, f, box, settings) for f in chosen), key=lambda f: f.iou)
    log_s, u0, v0, yaw, roll = best.params
    sigma = math.exp(log_s)
    cam = WeakPerspective(sigma, (u0 - camera.cx) / sigma, (v0 - camera.cy) / sigma)
    preset = settings.presets[best.preset]
    return HumanInit(
        id=human_id, bbox=tuple(float(v) for v in box), pose=poses[best.preset],
        phenotype=dict.fromkeys(names, 0.5), rotation=rotvec(rotation(yaw, roll)), camera=cam,
        score=score, extra={"init": "silhouette", "preset": preset,
                            "silhouette_iou": round(sil.iou(best.preset, best.params), 4),
                            "yaw_deg": round(math.degrees(yaw), 1),
                            "roll_deg": round(math.degrees(roll), 1), "cut_by": list(cut),
                            "note": WEAKEST_NOTE})


def human_params(model, human: HumanInit, camera: Camera):
    """The ``BodyParams`` of ``human`` in ``camera``'s frame (translation (tx, ty, f / sigma))."""
    from recon.bodies import BodyParams

    phen = [[human.phenotype.get(n, 0.5) for n in model.phenotype_names]]
    pose = model.pose_from_dict({b: torch.tensor(v) for b, v in human.pose.items()})
    return BodyParams(pose=pose, phenotype=torch.tensor(phen, dtype=model.dtype),
                      rotation=torch.tensor([human.rotation], dtype=model.dtype),
                      translation=torch.tensor([human.camera.translation(camera.f)],
                                               dtype=model.dtype))


def draw_human(model, human: HumanInit, camera: Camera) -> np.ndarray:
    """(H, W) bool: the full mesh of ``human`` drawn under ``camera`` (pinhole), the union of
    its faces in front of the camera."""
    import cv2

    with torch.no_grad():
        verts = model(human_params(model, human, camera), proxy=False).vertices[0]
    verts = verts.double().cpu().numpy()
    faces = model.faces.cpu().numpy()
    z = verts[:, 2]
    uv = camera.f * verts[:, :2] / np.maximum(z, 1e-6)[:, None] + (camera.cx, camera.cy)
    keep = (z[faces] > 1e-3).all(axis=1)
    tris = np.round(uv[faces[keep]] * 8.0).astype(np.int32)  # 3 bits of sub-pixel shift
    drawn = np.zeros((camera.height, camera.width), np.uint8)
    for tri in tris:
        cv2.fillConvexPoly(drawn, tri, 1, lineType=cv2.LINE_8, shift=3)
    return drawn.astype(bool)
