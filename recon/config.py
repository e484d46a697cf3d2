"""Structured configs: the schema of every config group, its registration and validation.

The YAML files under ``conf/`` are the options; the dataclasses here are their schema. Hydra
checks types and unknown keys when it composes; :func:`validate` then checks the meaning
(known method and ablation names, thresholds in range) and raises :class:`ReconError`
naming the key, the value and what was expected.

:func:`ablated_weights` and :func:`object_fit_options` are how the stages apply an ablation:
the ablation is a set of flags multiplied into the method's weights.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from recon.config_method import (  # noqa: F401 - the method schema, re-exported
    CollisionRampExtra,
    DepthPriorExtra,
    DepthSearchExtra,
    Extras,
    HumanScalePriorExtra,
    HumansStage,
    HumanWeights,
    IouSubsetExtra,
    JointStage,
    JointWeights,
    MethodConfig,
    ObjectsStage,
    PairDepthExtra,
    PhosaClassWeights,
    PhosaObjects,
    PhosaStage,
    ReprojectionExtra,
)
from recon.errors import input_error
from recon.inputs.photo_suite import NAME as PHOTO_SUITE

CONFIG_DIR = Path(__file__).resolve().parents[1] / "conf"
METHODS = ("ours", "paper", "phosa", "independent")
# The paper's own components (Table 3's first block) and the extras ours adds to the paper
# (its second block); each ablation file says which block it belongs to (AblationConfig.group).
PAPER_ABLATIONS = ("no_collision", "no_depth", "no_interaction", "no_occ_sil", "no_inpaint")
EXTRA_ABLATIONS = ("no_depth_search", "no_pair_depth", "no_collision_ramp", "no_reprojection",
                   "no_human_scale_prior", "no_depth_prior", "no_iou_subset",
                   "no_occluder_order")
ABLATIONS = ("full", *PAPER_ABLATIONS, *EXTRA_ABLATIONS)
ABLATION_GROUPS = ("none", "paper", "extra")
EXTRAS = ("depth_search", "pair_depth", "collision_ramp", "reprojection", "human_scale_prior",
          "depth_prior", "iou_subset", "occluder_order")
DETECTORS = ("colour_key", "coco")
BODY_MODELS = ("anny", "smplx")
INPAINTERS = ("telea", "ns", "biharmonic", "exemplar")
DEVICES = ("cpu", "cuda", "auto")
TRACKERS = ("rerun", "none")
HUMAN_DOF = ("rotation", "translation", "scale")
# Detections scoring lower are ignored (COCO detector): recon-prepare's --min-score default,
# and the run's threshold for a scene whose prepare.json names none.
DEFAULT_MIN_SCORE = 0.5


@dataclass
class DataConfig:
    root: str | None = None  # a folder of scene folders; null = the built-in suite
    # the built-in suite used when root is null: synth-v2 | synth-v1 | coco-persons (photos)
    suite: str = "synth-v2"
    # built-in suite only: tune (the only split to tune on) or test (published figures);
    # synth-v1 has one split and ignores this
    split: str = "test"
    suite_scenes: int | None = 12  # built-in suite only: its first N scenes (null = all 24)
    limit: int | None = None  # take the first N scenes (sorted by name)
    scenes: list[str] | None = None  # keep only these scene names
    detector: str = "colour_key"  # colour_key | coco
    detections: str = "detections.json"  # per-scene COCO results file (detector=coco)
    # detector=coco: detections scoring lower are ignored; null = each scene's own threshold
    # (the --min-score its prepare.json records), else DEFAULT_MIN_SCORE
    min_score: float | None = None
    # ignore each scene's camera.json and use PHOSA's f = long image side (robustness to an
    # unknown focal length)
    assume_default_focal: bool = False


@dataclass
class BodyConfig:
    model: str = "anny"  # anny | smplx
    topology: str = "default"  # mesh topology of the body model
    collision_topology: str = "notoes_collapse5pc"  # watertight low-res proxy for collisions
    model_path: str | None = None  # folder of the SMPL-X model files (model=smplx)


@dataclass
class AblationConfig:
    name: str = "full"
    group: str = "none"  # report block: none (full) | paper (its components) | extra (ours')
    collision: bool = True  # human-human and human-object collision terms
    depth: bool = True  # depth-ordering terms
    interaction: bool = True  # interaction terms (coarse and fine)
    occ_sil: bool = True  # occlusion-aware silhouette (eq. 12: inpainting, edge term, eta)
    inpaint: bool = True  # fit on inpainted occluder subsets (eta and edge term kept)
    depth_search: bool = True  # the extras: each flag switches one off
    pair_depth: bool = True
    collision_ramp: bool = True
    reprojection: bool = True
    human_scale_prior: bool = True
    depth_prior: bool = True
    iou_subset: bool = True
    occluder_order: bool = True


@dataclass
class OcclusionConfig:
    # tau: box IoU above which an instance occludes an object (the paper: 0.3; tuned: 0.0)
    iou_threshold: float = 0.0
    max_occluders: int = 4  # at most 2**max_occluders subsets per object
    inpainter: str = "telea"  # telea | ns | biharmonic | exemplar
    dilate: int = 2  # pixels the occluder mask grows before inpainting
    radius: int = 5  # inpainting radius in pixels


@dataclass
class OptimConfig:
    device: str = "auto"  # cpu | cuda | auto
    threads: int = 1  # torch CPU threads per job
    seed: int = 0


@dataclass
class RenderConfig:
    resolution: int = 160  # long side of the image the losses render at
    far: float = 100.0  # depth of background pixels
    crop_expansion: float = 0.3  # object crops: square box grown by this fraction


@dataclass
class TrackerConfig:
    kind: str = "rerun"  # rerun | none
    log_every: int = 10  # meshes are logged every log_every iterations
    app_id: str = "recon"


@dataclass
class CacheConfig:
    dir: str = MISSING
    enabled: bool = True


@dataclass
class Config:
    name: str = "sweep"  # multirun folder: multirun/<name>
    data: DataConfig = field(default_factory=DataConfig)
    body: BodyConfig = field(default_factory=BodyConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    ablation: AblationConfig = field(default_factory=AblationConfig)
    occlusion: OcclusionConfig = field(default_factory=OcclusionConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    cache: CacheConfig = field(default_factory=CacheConfig)


def register_configs() -> None:
    """Register the schema with Hydra's ConfigStore (idempotent).

    ``conf/config.yaml`` starts from ``recon_schema``, so every group option merges into a
    typed node: a typo in a key or a wrong type fails at composition.
    """
    ConfigStore.instance().store(name="recon_schema", node=Config)


def compose_config(overrides: Sequence[str] = (), *,
                   return_hydra_config: bool = False) -> DictConfig:
    """The job config ``recon-run <overrides>`` would get, composed with Hydra's compose API
    (for notebooks, scripts and tests); not validated (see :func:`validate`)."""
    from hydra import compose, initialize_config_dir

    register_configs()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides),
                       return_hydra_config=return_hydra_config)


def _check_choice(key: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise input_error("config", key, value, "one of " + ", ".join(allowed))


def _check_range(key: str, value: Any, lo: float, hi: float | None = None) -> None:
    ok = isinstance(value, int | float) and value >= lo and (hi is None or value <= hi)
    if not ok:
        expected = f"a number in [{lo}, {hi}]" if hi is not None else f"a number >= {lo}"
        raise input_error("config", key, value, expected)


def validate(cfg: DictConfig) -> None:
    """Check the meaning of a composed config; raise ReconError naming the first bad key."""
    _check_choice("method.name", cfg.method.name, METHODS)
    _check_choice("ablation.name", cfg.ablation.name, ABLATIONS)
    _check_choice("data.detector", cfg.data.detector, DETECTORS)
    if cfg.data.root is None and cfg.data.suite != PHOTO_SUITE:
        from recon.data.suite import resolve_split

        resolve_split(str(cfg.data.suite), str(cfg.data.split))  # names the bad key
    _check_choice("body.model", cfg.body.model, BODY_MODELS)
    _check_choice("occlusion.inpainter", cfg.occlusion.inpainter, INPAINTERS)
    _check_choice("optim.device", cfg.optim.device, DEVICES)
    _check_choice("tracker.kind", cfg.tracker.kind, TRACKERS)
    _check_range("occlusion.iou_threshold", cfg.occlusion.iou_threshold, 0.0, 1.0)
    _check_range("occlusion.max_occluders", cfg.occlusion.max_occluders, 0, 8)
    _check_range("occlusion.dilate", cfg.occlusion.dilate, 0)
    _check_range("occlusion.radius", cfg.occlusion.radius, 1)
    _check_range("optim.threads", cfg.optim.threads, 1)
    _check_range("tracker.log_every", cfg.tracker.log_every, 1)
    _check_range("render.resolution", cfg.render.resolution, 16)
    _check_range("render.far", cfg.render.far, 1e-3)
    if cfg.data.limit is not None:
        _check_range("data.limit", cfg.data.limit, 1)
    if cfg.data.get("min_score") is not None:
        _check_range("data.min_score", cfg.data.min_score, 0.0, 1.0)
    if cfg.body.model == "smplx" and not cfg.body.model_path:
        raise input_error("config", "body.model_path", cfg.body.model_path,
                          "the folder of the SMPL-X model files when body.model=smplx")
    for stage in ("humans", "objects", "joint"):
        node = cfg.method[stage]
        _check_range(f"method.{stage}.iterations", node.iterations, 0)
        _check_range(f"method.{stage}.lr", node.lr, 0.0)
    for key, dofs in (("method.humans.optimise", cfg.method.humans.optimise),
                      ("method.joint.optimise_humans", cfg.method.joint.optimise_humans)):
        for dof in dofs:
            _check_choice(key, dof, HUMAN_DOF)
    for stage in ("humans", "joint"):
        for term, weight in cfg.method[stage].weights.items():
            _check_range(f"method.{stage}.weights.{term}", weight, 0.0)
    _check_range("method.joint.lr_rotation", cfg.method.joint.lr_rotation, 0.0)
    _check_extras(cfg.method.extras)
    _check_ablation(cfg.ablation)
    if cfg.method.phosa.enabled:
        _check_phosa(cfg.method.phosa)
    _check_range("method.objects.hypotheses", cfg.method.objects.hypotheses, 1)
    _check_range("method.objects.exemplars", cfg.method.objects.exemplars, 1)
    _check_range("method.objects.edge_weight", cfg.method.objects.edge_weight, 0.0)


def _check_extras(extras) -> None:
    _check_range("method.extras.collision_ramp.factor", extras.collision_ramp.factor, 1.0)
    _check_range("method.extras.depth_search.candidates", extras.depth_search.candidates, 2, 64)
    _check_range("method.extras.depth_search.range", extras.depth_search.range, 0.0, 1.0)
    for key in ("humans_depth", "h_depth", "ho_depth"):
        _check_range(f"method.extras.pair_depth.{key}", extras.pair_depth[key], 0.0)
    for key in ("humans", "joint"):
        _check_range(f"method.extras.reprojection.{key}", extras.reprojection[key], 0.0)
    _check_range("method.extras.human_scale_prior.weight", extras.human_scale_prior.weight, 0.0)
    _check_range("method.extras.depth_prior.weight", extras.depth_prior.weight, 0.0)
    _check_range("method.extras.depth_prior.people_sigma", extras.depth_prior.people_sigma,
                 1e-3)
    _check_range("method.extras.occluder_order.margin", extras.occluder_order.margin, 0.0, 1.0)
    _check_range("method.extras.occluder_order.quantile", extras.occluder_order.quantile,
                 0.0, 1.0)


def _check_ablation(ab) -> None:
    _check_choice("ablation.group", ab.group, ABLATION_GROUPS)
    expected = ("paper" if ab.name in PAPER_ABLATIONS else
                "extra" if ab.name in EXTRA_ABLATIONS else "none")
    if ab.group != expected:
        raise input_error("config", "ablation.group", ab.group,
                          f"'{expected}' for ablation '{ab.name}'")


def _check_phosa(ph) -> None:
    if "default" not in ph.weights:
        raise input_error("config", "method.phosa.weights", sorted(ph.weights),
                          "a 'default' row beside the class rows")
    for cls, row in ph.weights.items():
        for term, weight in row.items():
            _check_range(f"method.phosa.weights.{cls}.{term}", weight, 0.0)
    for cls, z in ph.z_threshold.items():
        _check_range(f"method.phosa.z_threshold.{cls}", z, 0.0)
    _check_range("method.phosa.iterations", ph.iterations, 0)
    _check_range("method.phosa.lr", ph.lr, 0.0)
    _check_range("method.phosa.silhouette_resolution", ph.silhouette_resolution, 16)
    _check_range("method.phosa.max_gap", ph.max_gap, 1e-6)
    ob = ph.objects
    for key in ("hypotheses", "batch", "iterations"):
        _check_range(f"method.phosa.objects.{key}", ob[key], 1)
    _check_range("method.phosa.objects.resolution", ob.resolution, 16)
    _check_range("method.phosa.objects.reference_resolution", ob.reference_resolution, 16)
    if ob.edge_kernel < 3 or ob.edge_kernel % 2 == 0:
        raise input_error("config", "method.phosa.objects.edge_kernel", ob.edge_kernel,
                          "an odd number >= 3")


def extra_enabled(cfg: DictConfig, name: str) -> bool:
    """Whether ours' extra ``name`` runs: the method switches it on and the ablation keeps it."""
    if name not in EXTRAS:
        raise input_error("config", "extra", name, "one of " + ", ".join(EXTRAS))
    return bool(cfg.method.extras[name].enabled) and bool(cfg.ablation[name])


# Which ablation flag switches each weight off; weights not listed are never ablated.
_ABLATION_OF_TERM = {
    "collision": "collision", "h_collision": "collision", "ho_collision": "collision",
    "depth": "depth", "h_depth": "depth", "ho_depth": "depth",
    "interaction": "interaction", "h_interaction": "interaction",
    "ho_interaction": "interaction", "ho_interaction_fine": "interaction",
}  # occ_sil is not a weight flag: no_occ_sil changes the term's form (object_fit_options)


def ablated_weights(weights: Mapping[str, float], ablation: Mapping[str, Any]) -> dict[str, float]:
    """The stage's loss weights with the ablation's flags multiplied in (off -> 0).

    ``weights`` is ``cfg.method.<stage>.weights``, ``ablation`` is ``cfg.ablation``. A stage
    skips terms whose weight is 0, so an ablated term costs nothing.
    """
    out = {}
    for term, weight in weights.items():
        flag = _ABLATION_OF_TERM.get(term)
        keep = True if flag is None else bool(ablation[flag])
        out[term] = float(weight) if keep else 0.0
    return out


@dataclass(frozen=True)
class ObjectFitOptions:
    """How the object stage fits silhouettes once the ablation is applied."""

    inpainting: bool
    eta: bool
    edge_weight: float


def object_fit_options(cfg: DictConfig) -> ObjectFitOptions:
    """``no_occ_sil`` drops eq. 12: objects are fitted on the occluded mask with a plain masked
    L2 (no inpainting, no edge term, no eta). ``no_inpaint`` only stops the inpainting: the
    fit uses the occluded mask with eta and the edge term."""
    objects = cfg.method.objects
    if not cfg.ablation.occ_sil:
        return ObjectFitOptions(inpainting=False, eta=False, edge_weight=0.0)
    return ObjectFitOptions(inpainting=bool(objects.inpainting) and bool(cfg.ablation.inpaint),
                            eta=bool(objects.eta), edge_weight=float(objects.edge_weight))


def to_yaml(cfg: DictConfig) -> str:
    """The resolved config as YAML, without Hydra's own node."""
    container = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(container, dict)
    container.pop("hydra", None)
    return OmegaConf.to_yaml(OmegaConf.create(container))
