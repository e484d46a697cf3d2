"""Who moves in the joint stage, on known answers: uncertainty-scaled steps, people shifted
only along their viewing rays, people held (with and without objects), occluders held."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from optimize_support import CAM, joint_settings_with, planted_people, surfboard_in_front


def test_uncertain_steps_move_the_person_less_than_the_object():
    """The board behind the person against the masks, no depth search: gradient steps move
    both. With ours' uncertain_steps the person's rates are PHOSA's times sigma_p / (sigma_o
    z_o) (scale) and that times z_p (translation), so it moves far less; the board still
    comes forward."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    model = load_body_model("anny")
    moves = {}
    for sigmas in (None, (0.06, 0.2)):
        person, board = surfboard_in_front(model)
        z_o = float(board.pose.translation()[2])
        with torch.no_grad():
            z_p = float(person.world("proxy")[:, 2].mean())
            start = person.world("proxy").mean(0).clone()
        settings = joint_settings_with(iterations=40, depth_search=0, uncertain_steps=sigmas)
        record = optimise_joint([person], [board], grids_for_people([person], None),
                                grids_for_objects([board], None), CAM, settings)
        with torch.no_grad():
            moves[sigmas] = (float((person.world("proxy").mean(0) - start).norm()),
                             z_o - float(board.pose.translation()[2]))
        if sigmas is not None:
            ratio = 0.06 / (0.2 * z_o)
            assert record.meta["people_rates"] == pytest.approx([ratio, ratio * z_p])
        else:
            assert "people_rates" not in record.meta
    (person_free, board_free), (person_held, board_held) = moves[None], moves[(0.06, 0.2)]
    assert person_free > 0.02, moves  # PHOSA's rates: the person moves centimetres
    assert person_held < 0.35 * person_free, moves
    assert min(board_free, board_held) > 0.03, moves  # the board comes forward (4 cm)


def test_people_moved_along_their_rays_keep_their_image_position():
    """The board behind the person against the masks, no depth search: with the person's
    translation free the steps move it in 3D; shifted along its ray (ours' along_rays) or
    scaled about the camera centre (PHOSA) it keeps its origin's pixel and moves in depth,
    the ray shift at the person's own size."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    model = load_body_model("anny")

    def pixel_depth_size(person) -> tuple[np.ndarray, float, float]:
        with torch.no_grad():
            _, T, s = person.similarity()
        T = T.double().numpy()
        return (np.array([CAM.f * T[0] / T[2] + CAM.cx, CAM.f * T[1] / T[2] + CAM.cy]), T[2],
                float(s))

    moves = {}
    for optimise in (("translation", "scale"), ("ray",), ("scale",)):
        person, board = surfboard_in_front(model)
        pixel0, z0, s0 = pixel_depth_size(person)
        settings = joint_settings_with(iterations=40, depth_search=0,
                                       optimise_humans=optimise)
        optimise_joint([person], [board], grids_for_people([person], None),
                       grids_for_objects([board], None), CAM, settings)
        pixel1, z1, s1 = pixel_depth_size(person)
        moves[optimise] = (float(np.linalg.norm(pixel1 - pixel0)), abs(z1 - z0), s1 / s0)
    for along in (("ray",), ("scale",)):
        assert moves[along][0] < 1e-3, moves  # pixels
        assert moves[along][1] > 0.005, moves  # metres along the ray
    assert moves[("ray",)][2] == 1.0, moves  # its own size
    assert moves[("translation", "scale")][0] > 0.05, moves


def test_joint_stage_with_people_held_and_no_object_moves_nothing():
    """optimise_humans=() on a scene of people only: nothing to optimise; the stage takes no
    step (it used to fail on a loss without a gradient) and leaves the people where they
    were."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_people

    people = planted_people(load_body_model("anny"), gap=0.25)
    before = [p.similarity()[1].clone() for p in people]
    record = optimise_joint(people, [], grids_for_people(people, None), [], CAM,
                            joint_settings_with(iterations=20, optimise_humans=()))
    assert not record.history
    for p, T in zip(people, before, strict=True):
        assert torch.equal(p.similarity()[1], T)


def test_occluders_hold_keeps_a_person_the_object_is_seen_through():
    """The board behind the person against the masks, no depth search: gradient steps move
    both; with ours' occluders_hold and the person among the board's removed occluders the
    person stays exactly where it was and the board still comes forward."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    model = load_body_model("anny")
    moves = {}
    for hold in (False, True):
        person, board = surfboard_in_front(model)
        board.occluders = ("h0",)
        z_o = float(board.pose.translation()[2])
        start = person.similarity()[1].clone()
        settings = joint_settings_with(iterations=40, depth_search=0, hold_occluders=hold)
        record = optimise_joint([person], [board], grids_for_people([person], None),
                                grids_for_objects([board], None), CAM, settings)
        moves[hold] = (float((person.similarity()[1] - start).norm()),
                       z_o - float(board.pose.translation()[2]))
        assert record.meta.get("held", []) == (["h0"] if hold else [])
    assert moves[False][0] > 0.01, moves
    assert moves[True][0] == 0.0, moves
    assert moves[True][1] > 0.03, moves


def test_occluders_slowed_by_their_depth_uncertainty():
    """occluders_hold with ``rate: uncertain``: the person the board is seen through takes
    sigma_p z_p / (sigma_o z_o) of PHOSA's step (recorded), so it moves, by less than when
    free, and the board still comes forward; a person no object is seen through keeps rate 1."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import occluder_rates, optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    model = load_body_model("anny")
    person, board = surfboard_in_front(model)
    assert occluder_rates([person], [board], (0.06, 0.1)) == {}  # not an occluder yet
    board.occluders = ("h0",)
    with torch.no_grad():
        z_p = float(person.world("proxy").mean(0)[2])
    z_o = float(board.pose.translation()[2])
    expected = 0.06 * z_p / (0.1 * z_o)
    assert 0.0 < expected < 1.0
    assert occluder_rates([person], [board], (0.06, 0.1)) == {0: pytest.approx(expected)}
    assert occluder_rates([person], [board], (1.0, 0.01)) == {0: 1.0}  # at most PHOSA's
    assert occluder_rates([person], [board], None) == {0: 0.0}
    moves = {}
    for sigmas in (None, (0.06, 0.1)):
        person, board = surfboard_in_front(model)
        board.occluders = ("h0",) if sigmas else ()
        start = person.similarity()[1].clone()
        z_start = float(board.pose.translation()[2])
        settings = joint_settings_with(iterations=40, depth_search=0,
                                       hold_occluders=sigmas is not None,
                                       occluder_sigmas=sigmas)
        record = optimise_joint([person], [board], grids_for_people([person], None),
                                grids_for_objects([board], None), CAM, settings)
        moves[sigmas] = (float((person.similarity()[1] - start).norm()),
                         z_start - float(board.pose.translation()[2]))
        if sigmas:
            assert record.meta["occluder_rates"] == {"h0": pytest.approx(expected)}
            assert record.meta["held"] == []
    (person_free, _), (person_slow, board_slow) = moves[None], moves[(0.06, 0.1)]
    assert 0.0 < person_slow < person_free, moves
    assert board_slow > 0.03, moves
