"""The config tree composes for every group option, and bad configs fail naming the key."""

from __future__ import annotations

import functools

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf import OmegaConf

from recon.config import (
    ABLATIONS,
    CONFIG_DIR,
    METHODS,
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
    assert cfg.occlusion.iou_threshold == 0.3 and cfg.occlusion.max_occluders == 4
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


def test_phosa_is_a_delta_of_ours_without_human_stage_inpainting_or_collisions():
    ours, phosa = compose_config(), compose_config(["method=phosa"])
    assert not phosa.method.humans.enabled and not phosa.method.objects.inpainting
    assert list(phosa.method.joint.optimise_humans) == ["scale"]
    weights = phosa.method.joint.weights
    assert weights.h_collision == weights.ho_collision == 0
    assert weights.h_depth == weights.h_interaction == 0
    assert weights.ho_interaction == ours.method.joint.weights.ho_interaction
    assert phosa.method.joint.iterations == ours.method.joint.iterations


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


def test_ablation_grid_sweeps_every_ablation_and_three_thresholds():
    cfg = compose_config(["+experiment=ablation_grid"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert params["ablation"] == "glob(*)"
    assert params["occlusion.iou_threshold"] == "0.1,0.3,0.5"
    assert cfg.name == "ablation_grid" and cfg.hydra.sweep.dir == "multirun/ablation_grid"


def test_table1_sweeps_the_three_methods():
    cfg = compose_config(["+experiment=table1"], return_hydra_config=True)
    assert cfg.hydra.sweeper.params["method"] == "ours,phosa,independent"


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
    ("method.joint.depth_normalisation=pixels", "method.joint.depth_normalisation"),
    ("method.joint.collision_ramp=0.5", "method.joint.collision_ramp"),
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
