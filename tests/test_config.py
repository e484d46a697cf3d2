"""The config tree composes for every group option, and bad configs fail naming the key."""

from __future__ import annotations

import functools

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf import OmegaConf, open_dict

from recon.config import (
    ABLATIONS,
    CONFIG_DIR,
    EXTRA_ABLATIONS,
    EXTRAS,
    METHODS,
    PAPER_ABLATIONS,
    ablated_weights,
    object_fit_options,
    validate,
)
from recon.config import compose_config as compose_fresh
from recon.errors import ReconError

GROUPS = ("data", "body", "method", "ablation", "occlusion", "optim", "render", "tracker",
          "cache", "experiment")


@functools.cache
def _composed(overrides: tuple[str, ...], hydra: bool):
    return compose_fresh(overrides, return_hydra_config=hydra)


def compose_config(overrides=(), return_hydra_config=False):
    """Compose once per distinct override list (composition is slow); hand out copies."""
    return _composed(tuple(overrides), return_hydra_config).copy()


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONFIG_DIR / group).glob("*.yaml"))


def test_default_config_is_the_full_method_on_the_built_in_suite():
    cfg = compose_config()
    validate(cfg)
    assert cfg.method.name == "ours" and cfg.ablation.name == "full"
    assert cfg.data.root is None and cfg.data.suite == "synth-v2" and cfg.data.split == "test"
    assert cfg.occlusion.iou_threshold == 0.0 and cfg.occlusion.max_occluders == 4
    assert cfg.tracker.kind == "rerun" and cfg.body.model == "anny"
    assert cfg.method.humans.enabled and cfg.method.joint.enabled
    assert cfg.method.objects.inpainting and cfg.method.objects.eta


def test_method_and_ablation_options_match_the_names_validation_knows():
    assert options("method") == sorted(METHODS)
    assert options("ablation") == sorted(ABLATIONS)


@pytest.mark.parametrize("group", GROUPS)
def test_every_group_option_composes_and_validates(group):
    for option in options(group):
        prefix = "+" if group == "experiment" else ""  # experiments are appended
        overrides = [f"{prefix}{group}={option}"]
        if (group, option) == ("body", "smplx"):
            overrides.append("body.model_path=/models/smplx")
        cfg = compose_config(overrides)
        validate(cfg)
        if group in ("method", "ablation"):
            assert cfg[group].name == option


def test_ours_is_the_paper_with_every_extra_switched_on():
    from recon.pipeline_parts import stage_settings

    ours, paper = compose_config(), compose_config(["method=paper"])
    assert all(ours.method.extras[name].enabled for name in EXTRAS)
    assert not any(paper.method.extras[name].enabled for name in EXTRAS)
    for stage in ("humans", "objects", "joint"):  # the paper's settings are ours' base
        assert ours.method[stage] == paper.method[stage]
    p = stage_settings(paper)
    assert p.joint.depth_search == 0 and p.joint.collision_ramp == 1.0
    assert p.joint.depth_normalisation == p.humans.depth_normalisation == "phosa"
    assert p.joint.weights["reprojection"] == p.humans.weights["reprojection"] == 0.0
    assert p.humans.weights["scale_prior"] == 0.0
    o = stage_settings(ours)
    assert (o.joint.depth_search, o.joint.depth_search_range) == (9, 0.4)
    assert o.joint.collision_ramp == 20.0
    assert (o.joint.depth_normalisation, o.humans.depth_normalisation) == ("pair", "image")
    assert (o.joint.weights["h_depth"], o.joint.weights["ho_depth"]) == (10.0, 10.0)
    assert o.humans.weights["h_depth"] == 300.0
    assert o.joint.weights["reprojection"] == o.humans.weights["reprojection"] == 50.0
    assert o.humans.weights["scale_prior"] == 10.0
    assert o.joint.weights["depth_prior"] == 5.0 and o.joint.people_depth_sigma == 0.3
    assert p.joint.weights["depth_prior"] == 0.0
    assert o.joint.occluder_order and (o.joint.occluder_margin, o.joint.occluder_quantile) == \
        (0.1, 0.9)
    assert not p.joint.occluder_order


@pytest.mark.parametrize("ablation, check", [
    ("no_depth_search", lambda s: s.joint.depth_search == 0),
    ("no_pair_depth", lambda s: s.joint.depth_normalisation == "phosa"
     and s.humans.depth_normalisation == "phosa" and s.joint.weights["ho_depth"] == 1.0),
    ("no_collision_ramp", lambda s: s.joint.collision_ramp == 1.0),
    ("no_reprojection", lambda s: s.joint.weights["reprojection"] == 0.0
     and s.humans.weights["reprojection"] == 0.0),
    ("no_human_scale_prior", lambda s: s.humans.weights["scale_prior"] == 0.0),
    ("no_depth_prior", lambda s: s.joint.weights["depth_prior"] == 0.0),
    ("no_occluder_order", lambda s: not s.joint.occluder_order),
])
def test_each_extra_ablation_turns_off_only_its_extra(ablation, check):
    from dataclasses import asdict

    from recon.pipeline_parts import stage_settings

    full = stage_settings(compose_config())
    ablated = stage_settings(compose_config([f"ablation={ablation}"]))
    assert check(ablated) and not check(full)
    changed = {stage for stage in ("humans", "joint", "objects")
               if asdict(getattr(full, stage)) != asdict(getattr(ablated, stage))}
    assert changed <= {"humans", "joint"}
    cfg = compose_config([f"ablation={ablation}"])
    assert cfg.ablation.group == "extra" and ablation in EXTRA_ABLATIONS


def test_ablation_groups_name_the_report_blocks():
    for name in ABLATIONS:
        cfg = compose_config([f"ablation={name}"])
        expected = "none" if name == "full" else (
            "paper" if name in PAPER_ABLATIONS else "extra")
        assert cfg.ablation.group == expected, name
    assert len(PAPER_ABLATIONS) == 5 and len(EXTRA_ABLATIONS) == len(EXTRAS)
    bad = compose_config(["ablation=no_depth_search", "ablation.group=paper"])
    with pytest.raises(ReconError, match="ablation.group"):
        validate(bad)


def test_phosa_carries_the_released_numbers():
    """conf/method/phosa.yaml against PHOSA's constants (phosa/constants.py, 15f864d)."""
    cfg = compose_config(["method=phosa"])
    ph = cfg.method.phosa
    assert ph.enabled and not cfg.method.humans.enabled and not cfg.method.objects.inpainting
    assert (ph.iterations, ph.lr, ph.max_gap) == (400, 1e-3, 2.0)
    ob = ph.objects
    assert (ob.hypotheses, ob.iterations, ob.lr) == (2000, 50, 1e-3)
    assert (ob.edge_weight, ob.offscreen_weight, ob.edge_kernel, ob.edge_power) == \
        (0.5, 1000.0, 7, 0.5)
    assert ob.reference_resolution == 256 and cfg.render.crop_expansion == 0.3
    released = {  # inter, depth, inter_part, sil, collision, scale, scale_person
        "default": (20, 1, 50, 10, 2, 100, 100), "bat": (30, 0.01, 100, 20, 1, 1e4, 1e3),
        "bench": (30, 0.1, 50, 50, 10, 1e3, 100), "bicycle": (20, 1, 50, 10, 2, 100, 100),
        "laptop": (20, 0.01, 20, 10, 10, 1e3, 1e3), "motorcycle": (0, 1, 100, 20, 2, 100, 100),
        "surfboard": (50, 10, 100, 10, 20, 1e3, 1e3),
        "skateboard": (10, 0.01, 50, 10, 100, 1e4, 1e3),
        "tennis_racket": (30, 0.01, 500, 10, 10, 1e4, 100)}
    terms = ("inter", "depth", "inter_part", "sil", "collision", "scale", "scale_person")
    assert set(ph.weights) == set(released)
    for cls, row in released.items():
        assert tuple(ph.weights[cls][t] for t in terms) == row, cls
    assert dict(ph.z_threshold) == {"bat": 5, "bench": 3, "bicycle": 2, "laptop": 2.5,
                                    "motorcycle": 5, "skateboard": 3, "surfboard": 5,
                                    "tennis_racket": 5}
    from recon.categories import CATEGORIES
    from recon.losses import PHOSA_IMAGE_SIZE

    assert PHOSA_IMAGE_SIZE == 640
    expansions = {"bat": (0.5, 2.5), "bench": (0.3, 0.5), "bicycle": (0.0, 0.7),
                  "laptop": (0.2, 0.0), "motorcycle": (0.0, 0.7), "skateboard": (0.8, 0.5),
                  "surfboard": (0.0, 0.2), "tennis_racket": (0.4, 2.0)}
    for cls, (coarse, parts) in expansions.items():
        assert (CATEGORIES[cls].bbox_expansion, CATEGORIES[cls].part_bbox_expansion) == \
            (coarse, parts)
    assert CATEGORIES["bench"].body_parts == ("back", "buttocks")


def test_phosa_ablation_flags_reach_its_class_rows():
    from recon.pipeline_parts import stage_settings

    s = stage_settings(compose_config(["method=phosa", "ablation=no_interaction"]))
    assert all(r["inter"] == r["inter_part"] == 0 for r in s.joint.weights.values())
    assert s.joint.weights["bench"]["depth"] == 0.1


def test_phosa_config_without_a_default_row_fails_naming_the_key():
    cfg = compose_config(["method=phosa"])
    with open_dict(cfg):
        del cfg.method.phosa.weights["default"]
    with pytest.raises(ReconError, match="method.phosa.weights"):
        validate(cfg)


def test_independent_has_no_coherence_stages():
    cfg = compose_config(["method=independent"])
    assert not cfg.method.humans.enabled and not cfg.method.joint.enabled


def test_no_collision_zeroes_both_human_and_human_object_collision_weights():
    cfg = compose_config(["ablation=no_collision"])
    joint = ablated_weights(cfg.method.joint.weights, cfg.ablation)
    humans = ablated_weights(cfg.method.humans.weights, cfg.ablation)
    assert joint["h_collision"] == joint["ho_collision"] == humans["collision"] == 0.0
    assert joint["h_depth"] == cfg.method.joint.weights.h_depth > 0
    assert joint["scale_prior"] == cfg.method.joint.weights.scale_prior


@pytest.mark.parametrize("ablation, zeroed", [
    ("no_depth", {"h_depth", "ho_depth"}),
    ("no_interaction", {"h_interaction", "ho_interaction", "ho_interaction_fine"}),
    ("no_occ_sil", set()),  # the silhouette term stays, as a plain masked L2
    ("no_inpaint", set()),
    ("full", set()),
])
def test_each_ablation_switches_off_exactly_its_family(ablation, zeroed):
    cfg = compose_config([f"ablation={ablation}"])
    joint = ablated_weights(cfg.method.joint.weights, cfg.ablation)
    assert {term for term, w in joint.items() if w == 0.0} == zeroed


def test_no_occ_sil_fits_objects_with_plain_masked_l2():
    full = object_fit_options(compose_config())
    assert full.inpainting and full.eta and full.edge_weight == 0.5
    plain = object_fit_options(compose_config(["ablation=no_occ_sil"]))
    assert (plain.inpainting, plain.eta, plain.edge_weight) == (False, False, 0.0)
    no_inpaint = object_fit_options(compose_config(["ablation=no_inpaint"]))
    assert (no_inpaint.inpainting, no_inpaint.eta, no_inpaint.edge_weight) == (False, True, 0.5)


def test_ablation_grid_sweeps_every_ablation_and_three_thresholds():
    cfg = compose_config(["+experiment=ablation_grid"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert params["ablation"] == "glob(*)"
    assert params["occlusion.iou_threshold"] == "0.0,0.1,0.3"
    assert cfg.name == "ablation_grid" and cfg.hydra.sweep.dir == "multirun/ablation_grid"


def test_table1_sweeps_the_four_methods():
    cfg = compose_config(["+experiment=table1"], return_hydra_config=True)
    assert cfg.hydra.sweeper.params["method"] == "independent,phosa,paper,ours"


def test_output_folders_are_per_microsecond_and_sweeps_deterministic():
    cfg = compose_config(["name=grid"], return_hydra_config=True)
    raw = OmegaConf.to_container(cfg.hydra, resolve=False)
    assert raw["run"]["dir"] == "outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}"
    assert cfg.hydra.sweep.dir == "multirun/grid"
    assert raw["sweep"]["subdir"] == "${hydra.job.override_dirname}"
    assert "experiment" in cfg.hydra.job.config.override_dirname.exclude_keys


def test_slurm_launcher_composes_onto_submitit():
    cfg = compose_config(["hydra/launcher=slurm"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.timeout_min == 120
    callback = cfg.hydra.callbacks.slurm_queue._target_  # job states without sacct
    assert callback == "recon.harness.slurm_queue.SlurmQueueStatus"
    assert "slurm_queue" not in (compose_config([], return_hydra_config=True).hydra.callbacks or {})


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("RECON_CACHE_DIR", str(tmp_path))
    assert compose_fresh().cache.dir == str(tmp_path)


@pytest.mark.parametrize("override, key", [
    ("occlusion.iou_threshold=1.5", "occlusion.iou_threshold"),
    ("occlusion.iou_threshold=-0.1", "occlusion.iou_threshold"),
    ("method.name=bogus", "method.name"),
    ("ablation.name=no_everything", "ablation.name"),
    ("data.detector=yolo", "data.detector"),
    ("occlusion.inpainter=magic", "occlusion.inpainter"),
    ("optim.device=tpu", "optim.device"),
    ("method.joint.weights.occ_sil=-1", "method.joint.weights.occ_sil"),
    ("method.humans.optimise=[pose]", "method.humans.optimise"),
    ("tracker.log_every=0", "tracker.log_every"),
    ("data.limit=0", "data.limit"),
    ("body=smplx", "body.model_path"),
    ("method.extras.collision_ramp.factor=0.5", "method.extras.collision_ramp.factor"),
    ("method.extras.depth_search.candidates=1", "method.extras.depth_search.candidates"),
    ("method.extras.pair_depth.ho_depth=-1", "method.extras.pair_depth.ho_depth"),
    ("method.extras.reprojection.joint=-1", "method.extras.reprojection.joint"),
    ("method.extras.occluder_order.margin=-0.1", "method.extras.occluder_order.margin"),
    ("method.extras.occluder_order.quantile=1.5", "method.extras.occluder_order.quantile"),
])
def test_validation_names_the_bad_key(override, key):
    with pytest.raises(ReconError, match=f"'{key}'"):
        validate(compose_config([override]))


def test_unknown_group_option_is_refused_at_composition():
    with pytest.raises(MissingConfigException, match="ablation/bogus"):
        compose_config(["ablation=bogus"])


def test_unknown_key_or_wrong_type_is_refused_by_the_schema():
    with pytest.raises(ConfigCompositionException, match="collission"):
        compose_config(["method.joint.weights.h_collission=1"])
    with pytest.raises(ConfigCompositionException, match="iterations"):
        compose_config(["method.joint.iterations=many"])
