"""Structured configs: the schema of every config group, its registration and validation.

The YAML files under ``conf/`` are the options; the dataclasses here are their schema. Hydra
checks types and unknown keys when it composes; :func:`validate` then checks the meaning
(known method and ablation names, thresholds in range) and raises :class:`ReconError`
naming the key, the value and what was expected.

An ablation is a plain delta on the method config (``conf/ablation``); the stages read the
result through ``recon.stage_settings``.
"""

from __future__ import annotations

from collections.abc import Sequence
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
    HumanTerms,
    IouSubsetExtra,
    JointStage,
    JointTerms,
    MethodConfig,
    ObjectsStage,
    PairDepthExtra,
    PhosaClassWeights,
    PoseSearch,
    ReprojectionExtra,
)
from recon.errors import input_error
from recon.inputs.photo_suite import NAME as PHOTO_SUITE

CONFIG_DIR = Path(__file__).resolve().parents[1] / "conf"
METHODS = ("ours", "paper", "phosa", "independent")
ABLATION_GROUPS = ("none", "paper", "extra")


def _ablations_by_group() -> dict[str, tuple[str, ...]]:
    """Each ablation file's group (its ``ablation.group``): the one home of which block an
    ablation belongs to (Table 3's first block, the paper's components; its second, ours'
    extras)."""
    import yaml

    out: dict[str, list[str]] = {g: [] for g in ABLATION_GROUPS}
    for path in sorted((CONFIG_DIR / "ablation").glob("*.yaml")):
        group = (yaml.safe_load(path.read_text()) or {}).get("ablation", {}).get("group", "none")
        out.setdefault(group, []).append(path.stem)
    return {g: tuple(names) for g, names in out.items()}


_GROUPS = _ablations_by_group()
PAPER_ABLATIONS = _GROUPS["paper"]
EXTRA_ABLATIONS = _GROUPS["extra"]
ABLATIONS = (*_GROUPS["none"], *PAPER_ABLATIONS, *EXTRA_ABLATIONS)
EXTRAS = ("pruned_search", "subset_bound", "visible_rotation", "depth_search", "pair_depth",
          "collision_ramp",
          "reprojection", "human_scale_prior",
          "iou_subset", "occluder_order", "contact_evidence", "ground_first", "person_evidence",
          "near_person")
# Extras of ours that are switched off until they earn their place on the tuning split (no
# ablation: `method.extras.<name>.enabled=true` tries one).
OPTIONAL_EXTRAS = ("ground_plane", "depth_prior", "joint_humans", "proxy_depth",
                   "short_schedule", "uncertain_steps", "along_rays", "occluders_hold",
                   "subset_energy")
DETECTORS = ("colour_key", "coco")
BODY_MODELS = ("anny", "smplx")
INPAINTERS = ("telea", "ns", "biharmonic", "exemplar")
DEVICES = ("cpu", "cuda", "auto")
TRACKERS = ("rerun", "none")
HUMAN_DOF = ("rotation", "translation", "ray", "scale")
# Detections scoring lower are ignored (COCO detector): recon-prepare's --min-score default,
# and the run's threshold for a scene whose prepare.json names none.
DEFAULT_MIN_SCORE = 0.5


@dataclass
class DataConfig:
    root: str | None = None  # a folder of scene folders; null = the built-in suite
    # the built-in suite used when root is null: synth-v3 | synth-v2 | synth-v1 | coco-persons
    suite: str = "synth-v3"
    # built-in suite only: tune (the only split to tune on) or test (published figures), or
    # a kind's own pair: tune-occluded / test-occluded, tune-uneven / test-uneven;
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
    model_path: str | None = None  # folder of the SMPL-X model files (model=smplx)


@dataclass
class AblationConfig:
    """An ablation is a delta on the method config (``conf/ablation/<name>.yaml``, package
    _global_); this node names it and its report block."""

    name: str = "full"
    group: str = "none"  # report block: none (full) | paper (its components) | extra (ours')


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
    if cfg.data.limit is not None:
        _check_range("data.limit", cfg.data.limit, 1)
    if cfg.data.get("min_score") is not None:
        _check_range("data.min_score", cfg.data.min_score, 0.0, 1.0)
    if cfg.body.model == "smplx" and not cfg.body.model_path:
        raise input_error("config", "body.model_path", cfg.body.model_path,
                          "the folder of the SMPL-X model files when body.model=smplx")
    _check_method(cfg.method)
    _check_choice("ablation.group", cfg.ablation.group, ABLATION_GROUPS)


def _check_method(m) -> None:
    for stage in ("humans", "joint"):
        node = m[stage]
        if node.enabled:
            _check_range(f"method.{stage}.iterations", node.iterations, 0)
            _check_range(f"method.{stage}.lr", node.lr, 0.0)
    if m.humans.enabled:
        for dof in m.humans.optimise:
            _check_choice("method.humans.optimise", dof, HUMAN_DOF)
    if m.joint.enabled:
        for dof in m.joint.optimise_humans:
            _check_choice("method.joint.optimise_humans", dof, ("translation", "ray", "scale"))
    for stage, key in (("humans", "optimise"), ("joint", "optimise_humans")):
        if m[stage].enabled and {"translation", "ray"} <= set(m[stage][key]):
            raise input_error("config", f"method.{stage}.{key}", list(m[stage][key]),
                              "'translation' (free) or 'ray' (along the viewing ray), not both")
    if m.humans.enabled or m.joint.enabled:
        _check_weights(m.joint)
    _check_range("method.objects.exemplars", m.objects.exemplars, 1)
    ob = m.objects.search
    for key in ("hypotheses", "batch", "iterations"):
        _check_range(f"method.objects.search.{key}", ob[key], 1)
    for key in ("lr", "edge_weight", "offscreen_weight"):
        _check_range(f"method.objects.search.{key}", ob[key], 0.0)
    _check_range("method.objects.search.resolution", ob.resolution, 16)
    _check_range("method.objects.search.reference_resolution", ob.reference_resolution, 16)
    if ob.edge_kernel < 3 or ob.edge_kernel % 2 == 0:
        raise input_error("config", "method.objects.search.edge_kernel", ob.edge_kernel,
                          "an odd number >= 3")
    _check_extras(m.extras)


def _check_weights(j) -> None:
    if "default" not in j.weights:
        raise input_error("config", "method.joint.weights", sorted(j.weights),
                          "a 'default' row beside the class rows")
    for cls, row in j.weights.items():
        for term, weight in row.items():
            _check_range(f"method.joint.weights.{cls}.{term}", weight, 0.0)
    for cls, z in j.z_threshold.items():
        _check_range(f"method.joint.z_threshold.{cls}", z, 0.0)
    _check_range("method.joint.h_z_threshold", j.h_z_threshold, 0.0)
    _check_range("method.joint.silhouette_resolution", j.silhouette_resolution, 16)
    _check_range("method.joint.max_gap", j.max_gap, 1e-6)


_EXTRA_RANGES = {  # (extra, key): (lo, hi)
    ("collision_ramp", "factor"): (1.0, None), ("depth_search", "candidates"): (2, 64),
    ("depth_search", "range"): (0.0, 1.0), ("pair_depth", "humans_depth"): (0.0, None),
    ("pair_depth", "h_depth"): (0.0, None), ("pair_depth", "ho_depth"): (0.0, None),
    ("reprojection", "humans"): (0.0, None), ("reprojection", "joint"): (0.0, None),
    ("human_scale_prior", "weight"): (0.0, None), ("depth_prior", "weight"): (0.0, None),
    ("depth_prior", "people_sigma"): (1e-3, None), ("depth_prior", "object_fit_sigma"): (0.0, None),
    ("occluder_order", "margin"): (0.0, 1.0),
    ("occluder_order", "quantile"): (0.0, 1.0), ("near_person", "min_gap"): (0.0, 1.0),
    ("near_person", "min_move"): (0.0, 1.0),
    ("pruned_search", "hypotheses"): (1, None), ("pruned_search", "survivors"): (1, None),
    ("pruned_search", "iterations"): (0, None), ("subset_bound", "reach"): (0.0, None),
    ("visible_rotation", "iterations"): (0, None), ("subset_energy", "keep"): (1, 64),
    ("ground_plane", "people_sigma"): (1e-3, None), ("ground_plane", "object_sigma"): (1e-3, None),
    ("ground_plane", "gate"): (0.0, None), ("ground_plane", "weight"): (0.0, None),
    ("contact_evidence", "weight"): (0.0, None), ("contact_evidence", "delta"): (1e-4, None),
    ("contact_evidence", "expansion"): (0.0, None),
    ("contact_evidence", "min_overlap"): (0.0, 1.0),
    ("contact_evidence", "min_visible"): (0.0, 1.0),
}


def _check_extras(extras) -> None:
    """The settings of every extra that is switched on."""
    for (name, key), (lo, hi) in _EXTRA_RANGES.items():
        if extras[name].enabled:
            _check_range(f"method.extras.{name}.{key}", extras[name][key], lo, hi)


def to_yaml(cfg: DictConfig) -> str:
    """The resolved config as YAML, without Hydra's own node."""
    container = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(container, dict)
    container.pop("hydra", None)
    return OmegaConf.to_yaml(OmegaConf.create(container))
