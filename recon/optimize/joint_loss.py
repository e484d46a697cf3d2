"""The loss of the human and joint stages: one named function whose terms a reader can list.

    L = sil + depth + inter + inter_part + scale + scale_person          (PHOSA's joint loss)
        + h_collision + ho_collision + h_interaction                      (the paper's terms)
        + depth_prior + reprojection + ground + contact                   (ours' extras)

Each term comes out already times its weight: PHOSA's class rows (``LossSettings.rows``: an
object's terms its class's row, an object-object depth pair the mean of the two rows,
person-only terms the image's class row when it has exactly one object class, else
``default``); ho_collision the object's row's collision, h_collision and h_interaction the
person row's collision and inter. A term not in ``LossSettings.terms`` is not computed.

- sil: per object, ``silhouette_l2`` of its render in a crop against the target it was
  fitted to (every object's crop rendered in one call), keeping eta's pixels (PHOSA: the
  detected mask, other instances ignored; the paper: L_occ-sil without the chamfer), a ratio
  to the kept pixels; mean over objects;
- depth: ``pairwise_ordinal_depth`` over every instance, people included, counted at PHOSA's
  640 px image (or ours' pair_depth reduction);
- inter / inter_part / h_interaction: pairs by PHOSA's tests (``recon.losses.interaction``),
  decided every call without gradient; the centroids' MSE, mean over pairs;
- scale: sum over objects of (s - mean)^2 in PHOSA's units (half the object's size in
  metres); scale_person: sum over people of (s / s_ref - 1)^2 (s_ref 1, the regressor's size,
  unless ours' ground_first placed the person);
- h_collision / ho_collision: SDF penetration (``recon.losses.collision``) between people /
  between people and objects whose boxes overlap;
- depth_prior / reprojection: ``recon.losses.depth_prior`` / ``recon.losses.reprojection``;
- ground: ``recon.extras.ground_plane.plane_contact_loss`` of the supports placed on the
  plane (``JointEvidence.ground``); contact: ``recon.extras.contact_evidence``'s part-to-part
  loss over the contacts decided from the image (``JointEvidence.contacts``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from recon.categories import CATEGORIES
from recon.extras.contact_evidence import scene_contact_loss
from recon.extras.ground_plane import plane_contact_loss
from recon.losses import (
    PHOSA_IMAGE_SIZE,
    PlacedGrid,
    centroid_mse,
    coarse_partners,
    depth_prior,
    kind_pair_mask,
    overlapping_boxes,
    pair_collision,
    pairwise_ordinal_depth,
    part_pair_interacts,
    person_partners,
    reprojection,
    scene_collision,
    silhouette_l2,
)
from recon.optimize.common import observed_map, resample_mask, square_crop, weighted_total
from recon.optimize.state import ObjectFit, Person
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox

TERMS = ("sil", "depth", "inter", "inter_part", "scale", "scale_person", "h_collision",
         "ho_collision", "h_interaction", "depth_prior", "reprojection", "ground", "contact")
COLLISION_TERMS = ("h_collision", "ho_collision")


def weighted_sum(terms: dict[str, torch.Tensor], collision: float = 1.0,
                 stage: str = "joint") -> torch.Tensor:
    """The loss: the sum of the (already weighted) terms, collision terms times ``collision``;
    raises naming a term that is not finite, or when there is none."""
    return weighted_total(terms, {k: collision if k in COLLISION_TERMS else 1.0 for k in terms},
                          stage)


@dataclass(frozen=True)
class LossSettings:
    terms: frozenset[str]  # the terms computed (TERMS)
    rows: dict[str, dict[str, float]]  # PHOSA's class table: class (or "default") -> weights
    z_threshold: dict[str, float]  # person-object interaction z gap per class (m)
    h_z_threshold: float  # person-person interaction z gap (m)
    max_gap: float  # depth difference clamp
    resolution: int  # long side of the depth render
    silhouette_resolution: int
    crop_expansion: float
    use_eta: bool
    depth_reduction: str = "phosa"  # phosa | pair | image (pairwise_ordinal_depth)
    depth_proxy: bool = False  # ours' proxy_depth: people's proxies in the depth render
    # ours' pair_depth: (person-person, the rest) depth weights instead of the class rows
    depth_weights: tuple[float, float] | None = None
    person_scale_weight: float | None = None  # instead of the person row's scale_person
    depth_prior: float = 0.0  # weight (ours' depth_prior)
    people_depth_sigma: float = 0.3
    object_fit_sigma: float = 0.0  # added in quadrature to an object's relative size spread
    reprojection: float = 0.0  # weight (ours' reprojection)
    ground: float = 0.0  # weight (ours' ground_plane)
    contact: float = 0.0  # weight (ours' contact_evidence)
    contact_delta: float = 0.05  # its pseudo-Huber scale (m)

    def row(self, category: str) -> dict[str, float]:
        return self.rows.get(category, self.rows["default"])


@dataclass
class Pose:
    """world = s * R @ v + T for an instance's own-frame vertices v."""

    R: Tensor  # (3, 3)
    T: Tensor  # (3,)
    s: Tensor  # ()
    # a person's body meshes already turned by a constant R ({"full", "proxy"}: v @ R.T),
    # taken once for a stage that does not turn people (the joint stage)
    turned: dict[str, Tensor] | None = None

    def place(self, v: Tensor, which: str | None = None) -> Tensor:
        """world = s * R @ v + T for own-frame vertices v (``which``: v is that turned mesh)."""
        # the same arithmetic as Person.world: the reprojection anchor and the depth prior
        # compare against it, and a stage is at rest only where they are exactly zero
        if which is not None and self.turned is not None:
            return self.s * self.turned[which] + self.T
        return self.s * v @ self.R.T + self.T


def person_pose(p: Person, scale: Tensor | None = None, shift: Tensor | None = None,
                fixed: Pose | None = None) -> Pose:
    """A person's pose, times an extra intrinsic scale about the camera centre (PHOSA's) and
    with an extra translation (both optional); ``fixed`` is the person's pose taken earlier
    (:func:`fixed_person_pose`) for a stage that leaves the person's own parameters alone."""
    if fixed is not None:
        R, T, s, turned = fixed.R, fixed.T, fixed.s, fixed.turned
    else:
        (R, T, s), turned = p.similarity(), None
    if shift is not None:
        T = T + s * shift
    if scale is not None:
        T, s = scale * T, scale * s
    return Pose(R, T, s, turned)


def fixed_person_pose(p: Person) -> Pose:
    """The person's pose now, with its body meshes turned once (no gradient: for a stage that
    does not move the person's own rotation, translation and scale)."""
    with torch.no_grad():
        R, T, s = p.similarity()
        return Pose(R, T, s, {"full": p.body_full @ R.T, "proxy": p.body_proxy @ R.T})


def object_pose(o: ObjectFit) -> Pose:
    return Pose(o.pose.rotation(), o.pose.translation(), torch.exp(o.pose.log_s))


def depth_pair_weights(kinds: list[str], rows: list[dict[str, float]]) -> Tensor:
    """(N, N) depth weight per ordered pair: a pair with one object takes the object's row,
    two objects the mean of their rows, two people the person row (``rows`` per instance)."""
    n = len(kinds)
    w = torch.zeros(n, n)
    for i in range(n):
        for j in range(n):
            objs = [rows[k]["depth"] for k in (i, j) if kinds[k] == "object"]
            w[i, j] = sum(objs) / len(objs) if objs else rows[i]["depth"]
    return w


class JointEvidence:
    """What the image says, fixed over a stage: masks at the loss resolution, each object's
    silhouette crop and target, the class rows and the depth pair weights."""

    def __init__(self, people: list[Person], objects: list[ObjectFit], person_grids,
                 object_grids, camera: Camera, settings: LossSettings, device):
        from recon.optimize.common import loss_camera

        self.people, self.objects = people, objects
        self.person_grids, self.object_grids = person_grids, object_grids
        self.camera, self.settings = camera, settings
        self.kinds = ["human"] * len(people) + ["object"] * len(objects)
        classes = {o.category for o in objects}
        self.person_row = settings.row(classes.pop()) if len(classes) == 1 else \
            settings.rows["default"]
        self.rows = [settings.row(o.category) for o in objects]
        self.cam = loss_camera(camera, settings.resolution)
        self.area = (PHOSA_IMAGE_SIZE / max(self.cam.width, self.cam.height)) ** 2
        observed = observed_map([p.mask for p in people] + [o.visible_mask for o in objects],
                                self.cam, device)
        self.masks = observed[None] == torch.arange(len(self.kinds), device=device)[:, None, None]
        if settings.depth_weights is not None:
            hh, rest = settings.depth_weights
            mask = kind_pair_mask(self.kinds, "human", "human") if len(self.kinds) else None
            self.pair_weight = torch.full((len(self.kinds),) * 2, rest, device=device)
            if mask is not None:
                self.pair_weight[mask.to(device)] = hh
        else:
            self.pair_weight = depth_pair_weights(
                self.kinds, [self.person_row] * len(people) + self.rows).to(device)
        # each object's crop camera, target and eta's pixels, stacked for one render
        crops = [self._crop(o, device) for o in objects]
        self.crop_cameras = [c for c, _, _ in crops]
        self.crop_targets = torch.stack([t for _, t, _ in crops]) if crops else None
        self.crop_keeps = torch.stack([k for _, _, k in crops]) \
            if crops and settings.use_eta else None
        self.sil_weight = torch.tensor([r["sil"] for r in self.rows], device=device)
        self.person_pairs = kind_pair_mask(["human"] * len(people), "human", "human") \
            if people else None
        self.K = torch.as_tensor(camera.K, dtype=torch.float32, device=device)
        self.scale_ref = torch.tensor([p.scale_ref for p in people], device=device)
        with torch.no_grad():
            self.reference = torch.stack([p.world("proxy").mean(0) for p in people]) \
                if people else None
            self.log_z0 = None
        self.ground = None  # ours' ground_plane: recon.extras.ground_support.GroundRecord
        self.contacts = []  # ours' contact_evidence: recon.extras.contact_evidence.Contact
        self.sigma = torch.tensor([settings.people_depth_sigma] * len(people)
                                  + [math.hypot(o.scale_std / o.scale_mean,
                                               settings.object_fit_sigma) for o in objects],
                                  device=device)

    def _crop(self, o: ObjectFit, device) -> tuple[Camera, Tensor, Tensor | None]:
        boxes = [b for b in (mask_bbox(o.target), mask_bbox(o.visible_mask)) if b]
        crop = square_crop(boxes, self.settings.crop_expansion, self.camera,
                           self.settings.silhouette_resolution)
        m = resample_mask(o.target, crop, self.camera)
        keep = None
        if self.settings.use_eta:
            keep = torch.as_tensor(resample_mask(o.eta, crop, self.camera) | m,
                                   dtype=torch.float32, device=device)
        return crop, torch.as_tensor(m, dtype=torch.float32, device=device), keep


def _worlds(ev: JointEvidence, people: list[Pose], objects: list[Pose], with_full: bool = True):
    """People's full meshes (None unless ``with_full``), proxies and objects, placed."""
    full = [q.place(p.body_full, "full") for p, q in zip(ev.people, people, strict=True)] \
        if with_full else None
    proxy = [q.place(p.body_proxy, "proxy") for p, q in zip(ev.people, people, strict=True)]
    objs = [q.place(o.vertices) for o, q in zip(ev.objects, objects, strict=True)]
    return full, proxy, objs


def log_depths(ev: JointEvidence, people: list[Pose], objects: list[Pose]) -> Tensor:
    """(N,) log depth of each person's proxy centroid and each object's translation."""
    _, proxy, _ = _worlds(ev, people, objects, with_full=False)
    z = [torch.log(v[:, 2].mean()) for v in proxy] + [torch.log(q.T[2]) for q in objects]
    return torch.stack(z)


def joint_loss(ev: JointEvidence, people: list[Pose], objects: list[Pose]
               ) -> dict[str, Tensor]:
    """The weighted terms of L for the instances at ``people`` / ``objects`` poses."""
    st, on = ev.settings, ev.settings.terms
    full, proxy, objs = _worlds(ev, people, objects, with_full=not st.depth_proxy)
    anchor = (proxy + objs)[0] if (proxy or objs) else None
    zero = anchor.sum() * 0.0
    terms: dict[str, Tensor] = {}
    if objects and "sil" in on:
        # every object in its own crop, one render (one camera per mesh)
        s = render_meshes(objs, [o.faces for o in ev.objects], ev.crop_cameras,
                          settings=RenderSettings(), with_depth=False).silhouette
        per_object = silhouette_l2(s, ev.crop_targets, ev.crop_keeps, normalise="keep")
        terms["sil"] = (ev.sil_weight * per_object).mean()
    if objects and "scale" in on:
        half = torch.tensor([o.extent / 2 for o in ev.objects], device=zero.device)
        mean = torch.tensor([o.scale_mean for o in ev.objects], device=zero.device)
        w = torch.tensor([r["scale"] for r in ev.rows], device=zero.device)
        s = torch.stack([q.s for q in objects])
        terms["scale"] = (w * (half * (s - mean)) ** 2).sum()
    if people and "scale_person" in on:
        w = st.person_scale_weight if st.person_scale_weight is not None else \
            ev.person_row["scale_person"]
        s = torch.stack([q.s for q in people]) / ev.scale_ref
        terms["scale_person"] = w * ((s - 1.0) ** 2).sum()
    if "depth" in on and len(ev.kinds) > 1 and bool((ev.pair_weight > 0).any()):
        if st.depth_proxy:
            bodies, faces = proxy, [p.proxy_faces for p in ev.people]
        else:
            bodies, faces = full, [p.faces for p in ev.people]
        out = render_meshes(bodies + objs, faces + [o.faces for o in ev.objects], ev.cam,
                            settings=RenderSettings(),
                            with_depth=True, with_silhouette=False)  # depth and coverage only
        terms["depth"] = pairwise_ordinal_depth(out.depth, out.coverage, ev.masks, None,
                                                ev.pair_weight, st.max_gap, ev.area,
                                                reduction=st.depth_reduction)
    if people and objects and ("inter" in on or "inter_part" in on):
        inter, fine = _interaction(ev, proxy, objs)
        if "inter" in on:
            terms["inter"] = torch.stack(inter).mean() if inter else zero
        if "inter_part" in on:
            terms["inter_part"] = torch.stack(fine).mean() if fine else zero
    if len(people) > 1 and "h_interaction" in on:
        pairs = person_partners(proxy, st.h_z_threshold, ev.K)
        terms["h_interaction"] = ev.person_row["inter"] * torch.stack(
            [centroid_mse(proxy[a], proxy[b]) for a, b in pairs]).mean() if pairs else zero
    if "h_collision" in on or "ho_collision" in on:
        terms.update(_collision(ev, people, objects, proxy, objs, zero))
    if st.depth_prior > 0 and "depth_prior" in on and ev.log_z0 is not None:
        terms["depth_prior"] = st.depth_prior * depth_prior(
            log_depths(ev, people, objects), ev.log_z0, ev.sigma)
    if people and st.reprojection > 0 and "reprojection" in on:
        terms["reprojection"] = st.reprojection * reprojection(
            torch.stack([v.mean(0) for v in proxy]), ev.reference, ev.camera.f,
            float(max(ev.camera.width, ev.camera.height)))
    if "ground" in on and st.ground > 0 and ev.ground is not None and ev.ground.supports:
        terms["ground"] = st.ground * _ground(ev, proxy, objs)
    if "contact" in on and st.contact > 0 and ev.contacts:
        terms["contact"] = st.contact * scene_contact_loss(
            ev.contacts, proxy, [p.part_ids for p in ev.people], objs,
            [o.part_ids for o in ev.objects], st.contact_delta)
    return terms


def _ground(ev: JointEvidence, proxy: list[Tensor], objs: list[Tensor]) -> Tensor:
    sup = ev.ground.supports
    pts = torch.stack([(proxy if s.kind == "human" else objs)[s.index][s.vertex_ids].mean(0)
                       for s in sup])
    sigma = torch.tensor([s.sigma for s in sup], dtype=pts.dtype, device=pts.device)
    return plane_contact_loss(pts, ev.ground.plane, sigma)


def _interaction(ev: JointEvidence, proxy: list[Tensor], objs: list[Tensor]):
    st = ev.settings
    cats = [o.category for o in ev.objects]
    z_thr = [st.z_threshold.get(c, math.inf) for c in cats]
    parts = [{n: proxy[k][ids] for n, ids in p.part_ids.items()} for k, p in enumerate(ev.people)]
    coarse = coarse_partners(proxy, parts, objs, [CATEGORIES[c].body_parts for c in cats],
                             [CATEGORIES[c].bbox_expansion for c in cats], z_thr, ev.K)
    inter = [ev.rows[o]["inter"] * centroid_mse(proxy[p], objs[o]) for p, o in coarse]
    fine = []
    for body in parts:
        for o, obj in enumerate(ev.objects):
            for part, body_parts in obj.contacts.items():
                if part not in obj.part_ids:
                    continue
                a = objs[o][obj.part_ids[part]]
                for name in body_parts:
                    if name in body and len(body[name]) and part_pair_interacts(
                            a, body[name], CATEGORIES[obj.category].part_bbox_expansion,
                            z_thr[o], ev.K):
                        fine.append(ev.rows[o]["inter_part"] * centroid_mse(body[name], a))
    return inter, fine


def _collision(ev: JointEvidence, people: list[Pose], objects: list[Pose],
               proxy: list[Tensor], objs: list[Tensor], zero: Tensor) -> dict[str, Tensor]:
    on = ev.settings.terms
    grids = ([PlacedGrid(g, q.R, q.T, q.s) for g, q in zip(ev.person_grids, people, strict=True)]
             + [PlacedGrid(g, q.R, q.T, q.s) for g, q in zip(ev.object_grids, objects,
                                                             strict=True)])
    out = {}
    if "h_collision" in on and len(people) > 1:
        out["h_collision"] = ev.person_row["collision"] * scene_collision(
            grids[:len(people)], proxy, ev.person_pairs, with_pairs=False).total
    if "ho_collision" in on and people and objects:
        total = zero
        n = len(people)
        touching = overlapping_boxes(proxy, objs)
        for h in range(n):
            for o in range(len(objects)):
                if not touching[h][o]:
                    continue
                pair = (pair_collision(grids[h], objs[o], grids[n + o].translation)
                        + pair_collision(grids[n + o], proxy[h], grids[h].translation))
                total = total + ev.rows[o]["collision"] * pair
        out["ho_collision"] = total
    return out

