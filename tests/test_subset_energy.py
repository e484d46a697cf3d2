"""Ours' subset_energy: the occluder subset chosen by the scene's joint energy among the object
stage's best fits (recon.optimize.subset_energy), and which fits are kept for it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from optimize_support import CAM, ours_settings
from test_optimize_joint import _surfboard_behind

from recon.errors import ReconError
from recon.optimize.objects import Candidate, FitResult


def _board_options(model, chosen_depth: float, other_depth: float):
    """The person at 4 m and the board truly 4.8 m behind them (its visible mask what the
    person leaves of it): the object stage's winner places the board at ``chosen_depth``
    (fitted to the inpainted target, the person removed), the plain fit at ``other_depth``,
    both with one projection."""
    person, board = _surfboard_behind(model, start_depth=chosen_depth)
    plain_pose = dataclasses.replace(board.pose, uvl=board.pose.uvl.clone(),
                                     log_s=torch.tensor(math.log(other_depth / 4.8)))
    plain_pose.uvl[2] = math.log(other_depth)
    eta = ~person.mask  # the plain candidate's: the person's pixels may hide the board
    plain = dataclasses.replace(board, pose=plain_pose, target=board.visible_mask, eta=eta,
                                subset=(), occluders=(), alternatives=())
    board.alternatives = (plain,)
    return person, board


def _choose(person, board, run_joint=None):
    from recon.optimize.subset_energy import choose_by_energy, scene_energy
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    grids = grids_for_people([person], None)
    return choose_by_energy(
        [person], [board],
        lambda: scene_energy([person], [board], lambda o: grids_for_objects([o], None)[0],
                             grids, CAM, ours_settings().joint.loss, torch.device("cpu")),
        run_joint)


def test_the_joint_energy_takes_the_fit_behind_the_person_it_was_seen_through():
    """The inpainted fit put the board in front of its occluder (3.4 m); the plain fit at the
    true 4.8 m, same projection: on the detected mask with the plain eta both silhouettes
    score alike, and the person's pixels, where the board must be behind, decide: the plain
    fit is adopted (pose, target, eta, subset, occluders) and the winner kept as the
    alternative."""
    from recon.bodies import load_body_model

    person, board = _board_options(load_body_model("anny"), 3.4, 4.8)
    winner_target = board.target
    out = _choose(person, board)
    energies = out["o0"]["energies"]
    assert out["o0"]["chosen"] == 1 and energies[1] < energies[0]
    assert out["o0"]["subsets"] == [[0], []]
    assert float(board.pose.translation()[2]) == pytest.approx(4.8, rel=1e-5)
    assert board.subset == () and board.occluders == ()
    assert np.array_equal(board.target, board.visible_mask)
    assert len(board.alternatives) == 1 and board.alternatives[0].subset == (0,)
    assert np.array_equal(board.alternatives[0].target, winner_target)
    assert float(board.alternatives[0].pose.translation()[2]) == pytest.approx(3.4, rel=1e-5)


def test_the_winner_stays_when_it_is_the_lower_energy():
    """Swapped: the winner is behind the person (4.8 m), the plain fit in front (3.4 m)."""
    from recon.bodies import load_body_model

    person, board = _board_options(load_body_model("anny"), 4.8, 3.4)
    before = board.pose.uvl.clone()
    out = _choose(person, board)
    assert out["o0"]["chosen"] == 0
    assert torch.equal(board.pose.uvl, before) and board.subset == (0,)
    assert board.alternatives[0].subset == ()


def test_an_object_without_alternatives_is_left_alone():
    from recon.bodies import load_body_model

    person, board = _surfboard_behind(load_body_model("anny"), start_depth=3.4)
    assert _choose(person, board) == {}
    assert board.subset == (0,)


def _result(subset, iou, loss):
    cand = Candidate(tuple(subset), np.ones((2, 2), bool), None)
    return FitResult("e", cand, torch.eye(3), torch.zeros(3), 0.0, loss, iou)


@pytest.mark.parametrize("rule, keep, expected", [
    ("iou", 2, [(2,), ()]),         # the next best by IoU, then the plain fit
    ("iou", 3, [(2,), ()]),         # the plain fit is the third best: kept once
    ("iou", 4, [(2,), (), (1,)]),
    ("loss", 2, [(1,), ()]),        # by loss (1,) is next after the winner, then the plain
    ("iou", 1, [()]),               # keep 1: the plain fit alone
])
def test_the_alternatives_are_the_next_best_by_the_rule_and_the_plain_fit(rule, keep, expected):
    from recon.pipeline_parts import alternatives

    tried = [_result((), 0.50, 0.30), _result((0,), 0.90, 0.10), _result((1,), 0.40, 0.20),
             _result((2,), 0.80, 0.40)]
    chosen = 1  # (0,): the best by both rules
    got = alternatives(tried, chosen, keep, rule)
    assert [r.candidate.subset for r in got] == expected


def test_the_setting_reaches_the_stages_only_with_occluder_subsets():
    from recon.config import compose_config
    from recon.pipeline_parts import stage_settings

    on = ["tracker=none", "method.extras.subset_energy.enabled=true"]
    assert stage_settings(compose_config(["tracker=none"])).subset_energy is None
    assert stage_settings(compose_config(on)).subset_energy == (2, "start")
    assert stage_settings(compose_config([*on, "method.extras.subset_energy.keep=3",
                                          "method.extras.subset_energy.at=end"])
                          ).subset_energy == (3, "end")
    with pytest.raises(ReconError, match=r"subset_energy.at: 'later'"):
        stage_settings(compose_config([*on, "method.extras.subset_energy.at=later"]))
    assert stage_settings(compose_config([*on, "ablation=no_inpaint"])).subset_energy is None


def test_scored_after_the_joint_stage_each_fit_starts_from_the_same_scene():
    """``at=end``: the joint stage runs from each fit; between fits the person and the
    objects are put back, so each run starts where the human stage left the scene; the
    chosen fit is adopted at its own (unmoved) pose for the real joint stage."""
    from recon.bodies import load_body_model

    person, board = _board_options(load_body_model("anny"), 3.4, 4.8)
    starts = []

    def run_joint():  # a stand-in joint stage: records its start, then moves everything
        starts.append((float(person.log_s), float(board.pose.uvl[2]), board.subset))
        person.log_s = person.log_s + 0.5
        board.pose.uvl = board.pose.uvl + 1.0

    log_s0 = float(person.log_s)
    out = _choose(person, board, run_joint)
    assert starts == [(log_s0, pytest.approx(math.log(3.4)), (0,)),
                      (log_s0, pytest.approx(math.log(4.8)), ())]
    assert out["o0"]["chosen"] == 1
    assert float(person.log_s) == log_s0
    assert float(board.pose.uvl[2]) == pytest.approx(math.log(4.8))
    assert float(board.alternatives[0].pose.uvl[2]) == pytest.approx(math.log(3.4))
