"""Config to stage settings: the paper's stages, ours' extras where the method switches them
on and the ablation keeps them, or PHOSA's stages (``method.phosa.enabled``). The stages read
these frozen settings only, never the raw config."""

from __future__ import annotations

from dataclasses import dataclass

from recon.optimize.humans import HumanStageSettings
from recon.optimize.joint import JointStageSettings
from recon.optimize.objects import ObjectStageSettings
from recon.optimize.phosa import PhosaJointSettings
from recon.optimize.phosa_objects import PhosaObjectSettings

_HUMAN_KEYS = {"collision": "h_collision", "depth": "h_depth", "interaction": "h_interaction"}


@dataclass(frozen=True)
class StageSettings:
    humans_enabled: bool
    humans: HumanStageSettings
    objects: ObjectStageSettings | PhosaObjectSettings
    inpainting: bool
    joint_enabled: bool
    joint: JointStageSettings | PhosaJointSettings
    occlusion: dict
    detector: str = "colour_key"  # data.detector: what re-detects on inpainted crops


def stage_settings(cfg) -> StageSettings:
    """Read the method, ablation, occlusion and render groups into frozen stage settings: the
    paper's stages, ours' extras where the method switches them on and the ablation keeps
    them, or PHOSA's stages (``method.phosa.enabled``)."""
    from recon.config import EXTRAS, ablated_weights, extra_enabled, object_fit_options

    m, ab, ex = cfg.method, cfg.ablation, cfg.method.extras
    on = {name: extra_enabled(cfg, name) for name in EXTRAS}
    log_every = int(cfg.tracker.log_every)
    hw = {_HUMAN_KEYS[k]: v for k, v in ablated_weights(m.humans.weights, ab).items()}
    jw = ablated_weights(m.joint.weights, ab)
    if on["pair_depth"]:
        hw["h_depth"] = float(ex.pair_depth.humans_depth) if hw["h_depth"] else 0.0
        for key in ("h_depth", "ho_depth"):
            jw[key] = float(ex.pair_depth[key]) if jw[key] else 0.0
    hw["reprojection"] = float(ex.reprojection.humans) if on["reprojection"] else 0.0
    jw["reprojection"] = float(ex.reprojection.joint) if on["reprojection"] else 0.0
    hw["scale_prior"] = float(ex.human_scale_prior.weight) if on["human_scale_prior"] else 0.0
    jw["depth_prior"] = float(ex.depth_prior.weight) if on["depth_prior"] else 0.0
    humans = HumanStageSettings(
        iterations=int(m.humans.iterations), lr=float(m.humans.lr),
        optimise=tuple(m.humans.optimise), weights=hw,
        depth_normalisation="image" if on["pair_depth"] else "phosa",
        resolution=int(cfg.render.resolution), log_every=log_every)
    fit = object_fit_options(cfg)
    if m.phosa.enabled:
        objects, joint = phosa_settings(cfg, fit.edge_weight > 0, log_every)
        occlusion = {}
    else:
        objects = ObjectStageSettings(
            hypotheses=int(m.objects.hypotheses), iterations=int(m.objects.iterations),
            lr_rotation=float(m.objects.lr), exemplars=int(m.objects.exemplars),
            resolution=int(m.objects.resolution), edge_weight=fit.edge_weight,
            use_eta=fit.eta, crop_expansion=float(cfg.render.crop_expansion),
            seed=int(cfg.optim.seed), subset_rule="iou" if on["iou_subset"] else "loss")
        search = on["depth_search"]
        joint = JointStageSettings(
            iterations=int(m.joint.iterations), lr_human=float(m.joint.lr),
            lr_rotation=float(m.joint.lr_rotation),
            optimise_humans=tuple(m.joint.optimise_humans), weights=jw, use_eta=fit.eta,
            resolution=int(cfg.render.resolution),
            crop_expansion=float(cfg.render.crop_expansion),
            grip_exclusion=bool(m.joint.grip_exclusion),
            depth_normalisation="pair" if on["pair_depth"] else "phosa",
            collision_ramp=float(ex.collision_ramp.factor) if on["collision_ramp"] else 1.0,
            depth_search=int(ex.depth_search.candidates) if search else 0,
            depth_search_range=float(ex.depth_search.range),
            depth_search_people=bool(ex.depth_search.people),
            people_depth_sigma=float(ex.depth_prior.people_sigma), log_every=log_every,
            occluder_order=on["occluder_order"],
            occluder_margin=float(ex.occluder_order.margin),
            occluder_quantile=float(ex.occluder_order.quantile))
        occlusion = {k: cfg.occlusion[k] for k in
                     ("iou_threshold", "max_occluders", "inpainter", "dilate", "radius")}
    return StageSettings(bool(m.humans.enabled), humans, objects, fit.inpainting,
                         bool(m.joint.enabled), joint, occlusion, str(cfg.data.detector))


def phosa_settings(cfg, edges: bool, log_every: int
                   ) -> tuple[PhosaObjectSettings, PhosaJointSettings]:
    """PHOSA's object search and joint stage from ``method.phosa``, the ablation's flags
    multiplied into every class row (interaction: inter and inter_part; depth: depth)."""
    ph, ab = cfg.method.phosa, cfg.ablation
    flags = {"inter": ab.interaction, "inter_part": ab.interaction, "depth": ab.depth,
             "collision": ab.collision}
    rows = {cls: {term: float(w) * bool(flags.get(term, True)) for term, w in row.items()}
            for cls, row in ph.weights.items()}
    ob = ph.objects
    objects = PhosaObjectSettings(
        hypotheses=int(ob.hypotheses), batch=int(ob.batch), iterations=int(ob.iterations),
        lr=float(ob.lr), edge_weight=float(ob.edge_weight) if edges else 0.0,
        offscreen_weight=float(ob.offscreen_weight), edge_kernel=int(ob.edge_kernel),
        edge_power=float(ob.edge_power), reference_resolution=int(ob.reference_resolution),
        resolution=int(ob.resolution), crop_expansion=float(cfg.render.crop_expansion),
        seed=int(cfg.optim.seed))
    joint = PhosaJointSettings(
        iterations=int(ph.iterations), lr=float(ph.lr), weights=rows,
        z_threshold={k: float(v) for k, v in ph.z_threshold.items()},
        resolution=int(cfg.render.resolution),
        silhouette_resolution=int(ph.silhouette_resolution), max_gap=float(ph.max_gap),
        crop_expansion=float(cfg.render.crop_expansion), log_every=log_every)
    return objects, joint
