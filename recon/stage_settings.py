"""Config to stage settings: the method group (``conf/method``, after the ablation's delta)
read into the frozen settings of its named stages — objects, humans, joint — with ours'
extras where the method switches them on. The stages read these settings only, never the
raw config; no stage is chosen by type: every method runs the same stages, configured."""

from __future__ import annotations

from dataclasses import dataclass

from recon.errors import ReconError
from recon.extras.ground_support import GroundSettings
from recon.optimize.humans import HumanStageSettings
from recon.optimize.joint import JointStageSettings
from recon.optimize.joint_loss import LossSettings
from recon.optimize.objects import ObjectStageSettings
from recon.optimize.pose_search import PoseSearchSettings
from recon.optimize.pruned_search import PrunedSearchSettings
from recon.optimize.subset_rule import SUBSET_RULES


@dataclass(frozen=True)
class StageSettings:
    humans_enabled: bool
    humans: HumanStageSettings | None
    objects: ObjectStageSettings
    inpainting: bool
    joint_enabled: bool
    joint: JointStageSettings | None
    occlusion: dict
    detector: str = "colour_key"  # data.detector: what re-detects on inpainted crops
    # ours' ground_first: people placed on the fitted ground before the human stage (None: off)
    ground_first: GroundSettings | None = None
    # ours' subset_energy: (the object stage's best fits kept per object, "start" | "end":
    # the scene's energy before the joint stage or after it) for the joint energy to choose
    # among before the joint stage (None: off, the subset rule's winner stays)
    subset_energy: tuple[int, str] | None = None


def stage_settings(cfg) -> StageSettings:
    """The stages' settings for the composed ``cfg`` (method, occlusion, render, optim)."""
    m = cfg.method
    objects = object_settings(cfg)
    # ours' joint_humans: the joint stage alone places people (the human stage is skipped)
    humans_on = bool(m.humans.enabled) and not _on(cfg, "joint_humans")
    humans = human_settings(cfg) if humans_on else None
    joint = joint_settings(cfg) if m.joint.enabled else None
    occlusion = {k: cfg.occlusion[k] for k in
                 ("iou_threshold", "max_occluders", "inpainter", "dilate", "radius")}
    ground_first = None
    if _on(cfg, "ground_first"):
        g = m.extras.ground_first
        if int(g.min_people) < 1:
            raise ReconError(f"method.extras.ground_first.min_people: {g.min_people}; "
                             "expected a whole number >= 1")
        # objects (when on) are placed on the people's plane, not fitted with them
        ground_first = GroundSettings(float(g.people_sigma), float(g.object_sigma),
                                      float(g.gate), objects=bool(g.objects),
                                      objects_in_fit=False, min_people=int(g.min_people))
    subset_energy = None
    if _on(cfg, "subset_energy") and bool(m.objects.occluder_subsets) and bool(m.joint.enabled):
        at = str(m.extras.subset_energy.at)
        if at not in ("start", "end"):
            raise ReconError(f"method.extras.subset_energy.at: {at!r}; expected start or end")
        subset_energy = (int(m.extras.subset_energy.keep), at)
    return StageSettings(humans_on, humans, objects,
                         bool(m.objects.occluder_subsets), bool(m.joint.enabled), joint,
                         occlusion, str(cfg.data.detector), ground_first, subset_energy)


def _on(cfg, extra: str) -> bool:
    return bool(cfg.method.extras[extra].enabled)


def object_settings(cfg) -> ObjectStageSettings:
    ob = cfg.method.objects
    s = ob.search
    search = PoseSearchSettings(
        hypotheses=int(s.hypotheses), batch=int(s.batch), iterations=int(s.iterations),
        lr=float(s.lr), edge_weight=float(s.edge_weight),
        offscreen_weight=float(s.offscreen_weight), edge_kernel=int(s.edge_kernel),
        edge_power=float(s.edge_power), reference_resolution=int(s.reference_resolution),
        resolution=int(s.resolution), crop_expansion=float(cfg.render.crop_expansion),
        seed=int(cfg.optim.seed))
    pruned = None
    if _on(cfg, "pruned_search"):
        p = cfg.method.extras.pruned_search
        pruned = PrunedSearchSettings(hypotheses=int(p.hypotheses), survivors=int(p.survivors),
                                      iterations=int(p.iterations))
    rule = str(cfg.method.extras.iou_subset.exemplar_rule)
    if _on(cfg, "iou_subset") and rule not in SUBSET_RULES:
        raise ReconError(f"method.extras.iou_subset.exemplar_rule '{rule}': expected one of "
                         f"{', '.join(SUBSET_RULES)}")
    return ObjectStageSettings(search=search, exemplars=int(ob.exemplars),
                               use_eta=bool(ob.eta),
                               subset_rule="iou" if _on(cfg, "iou_subset") else "loss",
                               exemplar_rule=rule if _on(cfg, "iou_subset") else None,
                               pruned=pruned,
                               occluder_reach=float(cfg.method.extras.subset_bound.reach)
                               if _on(cfg, "subset_bound") else None,
                               visible_rotation=int(cfg.method.extras.visible_rotation.iterations)
                               if _on(cfg, "visible_rotation") else None)


def _loss_base(cfg) -> dict:
    j = cfg.method.joint
    return dict(
        rows={cls: {t: float(w) for t, w in row.items()} for cls, row in j.weights.items()},
        z_threshold={k: float(v) for k, v in j.z_threshold.items()},
        h_z_threshold=float(j.h_z_threshold), max_gap=float(j.max_gap),
        resolution=int(cfg.render.resolution),
        silhouette_resolution=int(j.silhouette_resolution),
        crop_expansion=float(cfg.render.crop_expansion), use_eta=bool(j.eta))


def human_settings(cfg) -> HumanStageSettings:
    """The paper's human stage: h_collision, depth (PHOSA's form) and h_interaction as its
    ``terms`` say; ours' pair_depth (depth as a mean over the image, its own weight),
    reprojection and human_scale_prior where switched on."""
    h, ex = cfg.method.humans, cfg.method.extras
    names = {"h_collision": "h_collision", "h_depth": "depth", "h_interaction": "h_interaction"}
    terms = {names[t] for t, on in h.terms.items() if on}
    extra = {}
    if _on(cfg, "pair_depth"):
        w = float(ex.pair_depth.humans_depth)
        extra.update(depth_reduction="image", depth_weights=(w, w))
    if _on(cfg, "reprojection"):
        terms.add("reprojection")
        extra["reprojection"] = float(ex.reprojection.humans)
    if _on(cfg, "proxy_depth"):
        extra["depth_proxy"] = True
    if _on(cfg, "person_evidence"):
        terms.discard("h_interaction")
    if _on(cfg, "human_scale_prior"):
        terms.add("scale_person")
        extra["person_scale_weight"] = float(ex.human_scale_prior.weight)
    loss = LossSettings(terms=frozenset(terms), **_loss_base(cfg), **extra)
    iterations, lr = _schedule(cfg, h)
    return HumanStageSettings(iterations=iterations, lr=lr, optimise=_people_dof(cfg, h.optimise),
                              loss=loss, log_every=int(cfg.tracker.log_every))


def _people_dof(cfg, optimise) -> tuple[str, ...]:
    """The people's parameters a stage optimises; ours' along_rays turns their free
    translation into a shift along each one's viewing ray ("ray": the image position kept)."""
    if _on(cfg, "along_rays"):
        return tuple("ray" if k == "translation" else k for k in optimise)
    return tuple(optimise)


def _schedule(cfg, stage) -> tuple[int, float]:
    """A stage's Adam steps and learning rate: its own, or scaled by ours' short_schedule
    (``factor`` times the steps, at the rate divided by ``factor``; at least one step)."""
    iterations, lr = int(stage.iterations), float(stage.lr)
    if _on(cfg, "short_schedule") and iterations > 0:
        factor = float(cfg.method.extras.short_schedule.factor)
        if not 0.0 < factor <= 1.0:
            raise ReconError(f"method.extras.short_schedule.factor: {factor}; expected a "
                             "fraction of the steps in (0, 1]")
        iterations, lr = max(1, round(iterations * factor)), lr / factor
    return iterations, lr


def joint_settings(cfg) -> JointStageSettings:
    """PHOSA's joint stage with the terms the method's ``terms`` switch on, and ours' extras
    (pair_depth, depth_prior, reprojection, collision_ramp, depth_search, occluder_order,
    ground_plane, contact_evidence: its part-to-part loss replaces inter and inter_part, so it
    is on only where one of them is, and the interaction ablation switches it off too)."""
    j, ex = cfg.method.joint, cfg.method.extras
    terms = {t for t, on in j.terms.items() if on}
    extra = {}
    if _on(cfg, "pair_depth"):
        extra.update(depth_reduction="pair",
                     depth_weights=(float(ex.pair_depth.h_depth), float(ex.pair_depth.ho_depth)))
    if _on(cfg, "depth_prior"):
        terms.add("depth_prior")
        extra.update(depth_prior=float(ex.depth_prior.weight),
                     people_depth_sigma=float(ex.depth_prior.people_sigma),
                     object_fit_sigma=float(ex.depth_prior.object_fit_sigma))
    if _on(cfg, "reprojection"):
        terms.add("reprojection")
        extra["reprojection"] = float(ex.reprojection.joint)
    if _on(cfg, "proxy_depth"):
        extra["depth_proxy"] = True
    if _on(cfg, "person_evidence"):
        terms.discard("h_interaction")
    if _on(cfg, "ground_plane"):
        terms.add("ground")
        extra["ground"] = float(ex.ground_plane.weight)
    if _on(cfg, "contact_evidence") and terms & {"inter", "inter_part"}:
        terms = (terms - {"inter", "inter_part"}) | {"contact"}
        extra.update(contact=float(ex.contact_evidence.weight),
                     contact_delta=float(ex.contact_evidence.delta))
    loss = LossSettings(terms=frozenset(terms), **_loss_base(cfg), **extra)
    steps = {}
    if _on(cfg, "ground_plane"):
        g = ex.ground_plane
        steps["ground"] = GroundSettings(float(g.people_sigma), float(g.object_sigma),
                                         float(g.gate), bool(g.objects))
    if _on(cfg, "contact_evidence") or _on(cfg, "ground_plane"):
        # the ground plane reads who rests on an object from the same decisions
        c = ex.contact_evidence
        steps["contact_decision"] = (float(c.expansion), float(c.min_overlap),
                                     float(c.min_visible), bool(c.through))
    if _on(cfg, "collision_ramp"):
        steps["collision_ramp"] = float(ex.collision_ramp.factor)
    if _on(cfg, "occluders_hold"):
        h = ex.occluders_hold
        steps["hold_occluders"] = True
        if str(h.rate) not in ("hold", "uncertain"):
            raise ReconError(f"method.extras.occluders_hold.rate: {h.rate!r}; expected hold "
                             "or uncertain")
        if str(h.rate) == "uncertain":
            sigmas = (float(h.people_sigma), float(h.object_sigma))
            if not min(sigmas) > 0:
                raise ReconError(f"method.extras.occluders_hold people_sigma / object_sigma: "
                                 f"{sigmas[0]} / {sigmas[1]}; expected positive numbers")
            steps["occluder_sigmas"] = sigmas
    if _on(cfg, "uncertain_steps"):
        u = ex.uncertain_steps
        sigmas = (float(u.people_sigma), float(u.object_sigma))
        if not min(sigmas) > 0:
            raise ReconError(f"method.extras.uncertain_steps people_sigma / object_sigma: "
                             f"{sigmas[0]} / {sigmas[1]}; expected positive numbers")
        steps["uncertain_steps"] = sigmas
    if _on(cfg, "depth_search"):
        ds = ex.depth_search
        steps.update(depth_search=int(ds.candidates), depth_search_range=float(ds.range),
                     depth_search_people=bool(ds.people))
    if _on(cfg, "occluder_order"):
        oo = ex.occluder_order
        if bool(oo.forward) and not float(oo.size_gate) >= 0:
            raise ReconError(f"method.extras.occluder_order.size_gate: {oo.size_gate}; "
                             "expected a number of size spreads >= 0")
        steps.update(occluder_order=True, occluder_margin=float(oo.margin),
                     occluder_quantile=float(oo.quantile),
                     occluder_forward=float(oo.size_gate) if bool(oo.forward) else None)
    if _on(cfg, "near_person"):
        offsets = tuple(float(d) for d in ex.near_person.offsets)
        if not offsets or min(offsets) < 0:
            raise ReconError(f"method.extras.near_person.offsets: {list(offsets)}; expected "
                             "one or more distances >= 0 (m behind the person)")
        steps["near_person"] = (offsets, float(ex.near_person.min_gap),
                                float(ex.near_person.min_move), bool(ex.near_person.keep_order))
    iterations, lr = _schedule(cfg, j)
    return JointStageSettings(iterations=iterations, lr=lr,
                              optimise_humans=_people_dof(cfg, j.optimise_humans), loss=loss,
                              log_every=int(cfg.tracker.log_every), **steps)
