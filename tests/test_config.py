"""The config tree composes for every group option, and bad configs fail naming the key."""

from __future__ import annotations

import dataclasses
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
    OPTIONAL_EXTRAS,
    PAPER_ABLATIONS,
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
    assert cfg.data.root is None and cfg.data.suite == "synth-v3" and cfg.data.split == "test"
    assert cfg.occlusion.iou_threshold == 0.0 and cfg.occlusion.max_occluders == 4
    assert cfg.tracker.kind == "rerun" and cfg.body.model == "anny"
    assert cfg.method.humans.enabled and cfg.method.joint.enabled
    assert cfg.method.objects.occluder_subsets and cfg.method.objects.eta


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


def _settings(overrides=()):
    from recon.stage_settings import stage_settings

    return stage_settings(compose_config(list(overrides)))


def test_ours_is_the_paper_with_every_extra_switched_on():
    ours, paper = compose_config(), compose_config(["method=paper"])
    assert all(ours.method.extras[name].enabled for name in EXTRAS)
    assert not any(paper.method.extras[name].enabled for name in EXTRAS)
    for stage in ("humans", "objects", "joint"):  # the paper's settings are ours' base
        assert ours.method[stage] == paper.method[stage]
    p = _settings(["method=paper"])
    assert p.joint.depth_search == 0 and p.joint.collision_ramp == 1.0
    assert p.joint.loss.depth_reduction == p.humans.loss.depth_reduction == "phosa"
    assert p.joint.loss.depth_weights is None and p.humans.loss.depth_weights is None
    assert p.joint.loss.reprojection == p.humans.loss.reprojection == 0.0
    assert "scale_person" not in p.humans.loss.terms and p.joint.loss.depth_prior == 0.0
    assert not p.joint.occluder_order and p.objects.subset_rule == "loss"
    o = _settings()
    assert (o.joint.depth_search, o.joint.depth_search_range) == (9, 0.4)
    assert o.joint.collision_ramp == 20.0
    assert (o.joint.loss.depth_reduction, o.humans.loss.depth_reduction) == ("pair", "image")
    assert o.joint.loss.depth_weights == (10.0, 10.0)
    assert o.humans.loss.depth_weights == (300.0, 300.0)
    assert o.joint.loss.reprojection == o.humans.loss.reprojection == 50.0
    assert o.humans.loss.person_scale_weight == 10.0 and "scale_person" in o.humans.loss.terms
    assert o.joint.loss.depth_prior == 0.0  # off until it earns its place (ours.yaml)
    on = _settings(["method.extras.depth_prior.enabled=true"])
    assert on.joint.loss.depth_prior == 5.0 and on.joint.loss.people_depth_sigma == 0.3
    assert o.joint.occluder_order and (o.joint.occluder_margin, o.joint.occluder_quantile) == \
        (0.1, 0.9)
    assert o.objects.subset_rule == "iou"
    assert p.objects.occluder_reach is None and o.objects.occluder_reach == 3.0
    assert p.objects.pruned is None and (o.objects.pruned.hypotheses, o.objects.pruned.iterations) \
        == (p.objects.search.hypotheses, p.objects.search.iterations)  # PHOSA's draw and steps


def test_the_paper_is_phosa_plus_its_additions():
    """Every PHOSA value the paper keeps is the same in both configs; the paper adds the human
    stage, occluder subsets, a second exemplar, the collision and person-person terms and
    people's translation in the joint stage."""
    ph, pa = compose_config(["method=phosa"]).method, compose_config(["method=paper"]).method
    assert pa.objects.search == ph.objects.search
    for key in ("iterations", "lr", "eta", "silhouette_resolution", "max_gap", "weights",
                "z_threshold"):
        assert pa.joint[key] == ph.joint[key], key
    for term in ("sil", "depth", "inter", "inter_part", "scale", "scale_person"):
        assert ph.joint.terms[term] and pa.joint.terms[term], term
    for term in ("h_collision", "ho_collision", "h_interaction"):
        assert not ph.joint.terms[term] and pa.joint.terms[term], term
    assert not ph.humans.enabled and pa.humans.enabled
    assert list(pa.humans.optimise) == ["rotation", "translation", "scale"]
    assert list(ph.joint.optimise_humans) == ["scale"]
    assert list(pa.joint.optimise_humans) == ["translation", "scale"]
    assert (ph.objects.exemplars, pa.objects.exemplars) == (1, 2)
    assert not ph.objects.occluder_subsets and pa.objects.occluder_subsets


@pytest.mark.parametrize("ablation, check", [
    ("no_depth_search", lambda s: s.joint.depth_search == 0),
    ("no_pair_depth", lambda s: s.joint.loss.depth_reduction == "phosa"
     and s.humans.loss.depth_reduction == "phosa" and s.joint.loss.depth_weights is None),
    ("no_collision_ramp", lambda s: s.joint.collision_ramp == 1.0),
    ("no_reprojection", lambda s: s.joint.loss.reprojection == 0.0
     and s.humans.loss.reprojection == 0.0),
    ("no_human_scale_prior", lambda s: "scale_person" not in s.humans.loss.terms),
    ("no_occluder_order", lambda s: not s.joint.occluder_order),
    ("no_iou_subset", lambda s: s.objects.subset_rule == "loss"),
    ("no_pruned_search", lambda s: s.objects.pruned is None),
    ("no_subset_bound", lambda s: s.objects.occluder_reach is None),
    ("no_visible_rotation", lambda s: s.objects.visible_rotation is None),
    ("no_contact_evidence", lambda s: "contact" not in s.joint.loss.terms
     and {"inter", "inter_part"} <= s.joint.loss.terms),
    ("no_near_person", lambda s: s.joint.near_person is None),
])
def test_each_extra_ablation_turns_off_only_its_extra(ablation, check):
    from dataclasses import asdict

    full = _settings()
    ablated = _settings([f"ablation={ablation}"])
    assert check(ablated) and not check(full)
    object_stage = ("no_iou_subset", "no_pruned_search", "no_subset_bound",
                    "no_visible_rotation")
    stages = ("humans", "joint") if ablation not in object_stage else ("objects",)
    changed = {stage for stage in ("humans", "joint", "objects")
               if asdict(getattr(full, stage)) != asdict(getattr(ablated, stage))}
    assert changed <= set(stages)
    cfg = compose_config([f"ablation={ablation}"])
    assert cfg.ablation.group == "extra" and ablation in EXTRA_ABLATIONS
    assert cfg.method.extras[ablation.removeprefix("no_")].enabled is False


def test_joint_humans_skips_the_human_stage_of_ours_only_when_switched_on():
    assert "joint_humans" in OPTIONAL_EXTRAS and "joint_humans" not in EXTRAS
    off, on = _settings(), _settings(["method.extras.joint_humans.enabled=true"])
    assert off.humans_enabled and off.humans is not None
    assert not on.humans_enabled and on.humans is None
    assert on.joint == off.joint and on.objects == off.objects


def test_proxy_depth_switches_the_depth_render_of_both_stages_only():
    assert "proxy_depth" in OPTIONAL_EXTRAS and "proxy_depth" not in EXTRAS
    off, on = _settings(), _settings(["method.extras.proxy_depth.enabled=true"])
    assert not off.humans.loss.depth_proxy and not off.joint.loss.depth_proxy
    assert on.humans.loss.depth_proxy and on.joint.loss.depth_proxy
    assert dataclasses.replace(on.joint.loss, depth_proxy=False) == off.joint.loss
    assert dataclasses.replace(on.humans.loss, depth_proxy=False) == off.humans.loss
    assert on.objects == off.objects


def test_person_evidence_drops_only_the_papers_person_pull_from_both_stages():
    assert "person_evidence" in EXTRAS and "ground_first" in EXTRAS
    ours, back = _settings(), _settings(["ablation=no_person_evidence"])
    for stage in ("humans", "joint"):
        on, off = getattr(ours, stage).loss.terms, getattr(back, stage).loss.terms
        assert off - on == {"h_interaction"} and on <= off
    assert "h_interaction" in _settings(["method=paper"]).humans.loss.terms


def test_short_schedule_halves_the_steps_and_doubles_the_rate_of_both_stages():
    """Ours' optional short_schedule: 200 steps at 2e-3 in the human and joint stages where
    ours and the paper take PHOSA's 400 at 1e-3; the object search's own schedule is
    untouched; a stage's own step count scales with it (a smoke run's 3 steps become 2)."""
    assert "short_schedule" in OPTIONAL_EXTRAS and "short_schedule" not in EXTRAS
    on = ["method.extras.short_schedule.enabled=true"]
    short, ours, paper = _settings(on), _settings(), _settings(["method=paper"])
    for stage in ("humans", "joint"):
        assert (getattr(short, stage).iterations, getattr(short, stage).lr) == (200, 2e-3)
        for other in (ours, paper):
            assert (getattr(other, stage).iterations, getattr(other, stage).lr) == (400, 1e-3)
    assert short.objects == ours.objects
    quick = _settings([*on, "method.joint.iterations=3", "method.humans.iterations=0"])
    assert (quick.joint.iterations, quick.humans.iterations) == (2, 0)
    with pytest.raises(ReconError, match="short_schedule.factor"):
        _settings([*on, "method.extras.short_schedule.factor=2"])


def test_the_ground_plane_is_off_in_ours_until_switched_on():
    assert "ground_plane" in OPTIONAL_EXTRAS and "ground_plane" not in EXTRAS
    assert not compose_config().method.extras.ground_plane.enabled
    off, on = _settings(), _settings(["method.extras.ground_plane.enabled=true"])
    assert off.joint.ground is None and "ground" not in off.joint.loss.terms
    assert on.joint.ground is not None and "ground" in on.joint.loss.terms


def test_ablation_groups_name_the_report_blocks():
    for name in ABLATIONS:
        cfg = compose_config([f"ablation={name}"])
        expected = "none" if name == "full" else (
            "paper" if name in PAPER_ABLATIONS else "extra")
        assert cfg.ablation.group == expected, name
        assert cfg.ablation.name == name
    assert set(PAPER_ABLATIONS) == {"no_collision", "no_depth", "no_interaction", "no_occ_sil",
                                    "no_inpaint"}
    assert {a.removeprefix("no_") for a in EXTRA_ABLATIONS} == set(EXTRAS)
    with pytest.raises(ReconError, match="ablation.group"):
        validate(compose_config(["ablation.group=other"]))


def test_phosa_carries_the_released_numbers():
    """conf/method/phosa.yaml against PHOSA's constants (phosa/constants.py, 15f864d)."""
    cfg = compose_config(["method=phosa"])
    m = cfg.method
    assert not m.humans.enabled and not m.objects.occluder_subsets and m.joint.enabled
    assert (m.joint.iterations, m.joint.lr, m.joint.max_gap) == (400, 1e-3, 2.0)
    ob = m.objects.search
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
    assert set(m.joint.weights) == set(released)
    for cls, row in released.items():
        assert tuple(m.joint.weights[cls][t] for t in terms) == row, cls
    assert dict(m.joint.z_threshold) == {"bat": 5, "bench": 3, "bicycle": 2, "laptop": 2.5,
                                         "motorcycle": 5, "skateboard": 3, "surfboard": 5,
                                         "tennis_racket": 5}
    s = _settings(["method=phosa"])
    assert s.joint.loss.terms == {"sil", "depth", "inter", "inter_part", "scale",
                                  "scale_person"}  # collision listed, never computed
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


def test_phosa_ablations_reach_its_terms():
    s = _settings(["method=phosa", "ablation=no_interaction"])
    assert not {"inter", "inter_part"} & s.joint.loss.terms
    assert s.joint.loss.rows["bench"]["depth"] == 0.1


def test_phosa_config_without_a_default_row_fails_naming_the_key():
    cfg = compose_config(["method=phosa"])
    with open_dict(cfg):
        del cfg.method.joint.weights["default"]
    with pytest.raises(ReconError, match="method.joint.weights"):
        validate(cfg)


def test_independent_has_no_coherence_stages():
    cfg = compose_config(["method=independent"])
    assert not cfg.method.humans.enabled and not cfg.method.joint.enabled


@pytest.mark.parametrize("ablation, humans, joint", [
    ("no_collision", {"h_collision"}, {"h_collision", "ho_collision"}),
    ("no_depth", {"depth"}, {"depth"}),
    ("no_interaction", {"h_interaction"}, {"inter", "inter_part", "h_interaction"}),
    ("no_occ_sil", set(), set()),  # the silhouette term stays, without eta
    ("no_inpaint", set(), set()),
    ("full", set(), set()),
])
def test_each_paper_ablation_switches_off_exactly_its_family(ablation, humans, joint):
    full, ablated = _settings(["method=paper"]), _settings(["method=paper",
                                                            f"ablation={ablation}"])
    assert full.humans.loss.terms - ablated.humans.loss.terms == humans
    assert full.joint.loss.terms - ablated.joint.loss.terms == joint
    assert ablated.joint.loss.terms <= full.joint.loss.terms


def test_the_interaction_ablation_takes_ours_contact_term_with_it():
    """Ours' contact term replaces the paper's inter / inter_part (and person_evidence drops
    h_interaction), so ``no_interaction`` must switch the contact term off for ours: else
    it would be the one ablation that leaves ours unchanged."""
    full = _settings(["method=ours"])
    assert "contact" in full.joint.loss.terms
    assert not {"inter", "inter_part", "h_interaction"} & full.joint.loss.terms
    ablated = _settings(["method=ours", "ablation=no_interaction"])
    assert full.joint.loss.terms - ablated.joint.loss.terms == {"contact"}
    assert ablated.joint.contact_decision == full.joint.contact_decision  # still decided
    without = _settings(["method=ours", "ablation=no_contact_evidence"])
    assert {"inter", "inter_part"} <= without.joint.loss.terms  # the paper's terms back
    for name in PAPER_ABLATIONS:
        assert _settings(["method=ours", f"ablation={name}"]) != full, name


def test_no_occ_sil_fits_objects_with_plain_masked_l2():
    full = _settings(["method=paper"])
    assert full.inpainting and full.objects.use_eta and full.objects.search.edge_weight == 0.5
    plain = _settings(["method=paper", "ablation=no_occ_sil"])
    assert (plain.inpainting, plain.objects.use_eta, plain.objects.search.edge_weight) == \
        (False, False, 0.0)
    assert not plain.joint.loss.use_eta and full.joint.loss.use_eta
    no_inpaint = _settings(["method=paper", "ablation=no_inpaint"])
    assert (no_inpaint.inpainting, no_inpaint.objects.use_eta,
            no_inpaint.objects.search.edge_weight) == (False, True, 0.5)


def test_ablation_grid_sweeps_every_ablation_and_three_thresholds():
    cfg = compose_config(["+experiment=ablation_grid"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert params["ablation"] == "glob(*)"
    assert params["occlusion.iou_threshold"] == "0.0,0.1,0.3"
    # tau outermost (the basic sweeper's product follows the keys' order): parallel workers
    # run different ablations at one tau, never one stage twice at once
    assert list(params) == ["occlusion.iou_threshold", "ablation"]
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
    ("method.joint.weights.bench.sil=-1", "method.joint.weights.bench.sil"),
    ("method.objects.search.edge_kernel=4", "method.objects.search.edge_kernel"),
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
    ("method.extras.pruned_search.survivors=0", "method.extras.pruned_search.survivors"),
    ("method.extras.subset_bound.reach=-1", "method.extras.subset_bound.reach"),
])
def test_validation_names_the_bad_key(override, key):
    with pytest.raises(ReconError, match=f"'{key}'"):
        validate(compose_config([override]))


def test_unknown_group_option_is_refused_at_composition():
    with pytest.raises(MissingConfigException, match="ablation/bogus"):
        compose_config(["ablation=bogus"])


def test_unknown_key_or_wrong_type_is_refused_by_the_schema():
    with pytest.raises(ConfigCompositionException, match="collission"):
        compose_config(["method.joint.terms.h_collission=true"])
    with pytest.raises(ConfigCompositionException, match="iterations"):
        compose_config(["method.joint.iterations=many"])


def test_along_rays_turns_the_peoples_translation_into_a_shift_along_their_rays():
    """Ours' optional along_rays: both stages shift people along their rays ("ray") instead
    of translating them freely; off, both keep the paper's translation; both at once is
    refused by name."""
    from recon.config import EXTRAS, OPTIONAL_EXTRAS

    assert "along_rays" in OPTIONAL_EXTRAS and "along_rays" not in EXTRAS
    off = _settings()
    on = _settings(["method.extras.along_rays.enabled=true"])
    assert "translation" in off.humans.optimise and "translation" in off.joint.optimise_humans
    assert on.humans.optimise == ("rotation", "ray", "scale")
    assert on.joint.optimise_humans == ("ray", "scale")
    assert on.objects == off.objects
    with pytest.raises(ReconError, match="method.joint.optimise_humans.*not both"):
        validate(compose_config(["method.joint.optimise_humans=[translation,ray]"]))
