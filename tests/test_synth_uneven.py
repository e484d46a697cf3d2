"""The uneven kind: people and objects not all on one flat ground (recon.data.uneven), drawn
only by name so the suites that cycle through the kinds stay as they were."""

from __future__ import annotations

import filecmp
import re
from pathlib import Path

import numpy as np
import pytest

from recon.data.generate import generate_suite
from recon.data.synth import ALL_KINDS, KINDS
from recon.objects import load_library
from recon.scene_io import read_scene

# seed 3's first four uneven scenes hold a bench sitter, standing people on a kerb on a
# sloping ground, a cyclist on a kerb and a skateboarder in the air
SEED, COUNT = 3, 4
TOUCH = 0.05  # m: meshes this close are in contact (benchmarks/contacts.py's --touch)
SOLE_TOLERANCE = 0.03  # m: a flat sole on a 6 degree slope dips 1-2 cm at heel or toe


@pytest.fixture(scope="module")
def suite(tmp_path_factory, body_model):
    out = tmp_path_factory.mktemp("uneven")
    return generate_suite(out, seed=SEED, count=COUNT, kind="uneven", model=body_model,
                          library=load_library(), version="v3")


def _files(folder: Path) -> list[Path]:
    return sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())


def _heights(scene, inst) -> np.ndarray:
    """Each vertex's height above the scene's main ground plane (m)."""
    ground = scene.meta["support"]["ground"]
    return np.asarray(inst.vertices, float) @ np.asarray(ground["normal"]) + ground["height"]


def _by_id(scene, instance_id: str):
    return next(i for i in scene.instances if i.id == instance_id)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _gap(a, b) -> float:
    """The smallest distance from a vertex of ``a`` to the surface of ``b`` (m)."""
    import trimesh

    surface = trimesh.Trimesh(np.asarray(b.vertices, float), np.asarray(b.faces), process=False)
    return float(trimesh.proximity.closest_point(surface, np.asarray(a.vertices, float))[1].min())


def _notes(scene, label: str) -> list[tuple[float | None, list[str]]]:
    """The uneven notes starting with ``label``: (the number they give, the ids they name)."""
    out = []
    for note in scene.meta["uneven"]:
        if note.startswith(label):
            number = re.match(r"\w+ ([\d.]+)", note)
            ids = re.findall(r"\b[ho]\d+\b", note.split(":", 1)[1]) if ":" in note else []
            out.append((float(number.group(1)) if number else None, ids))
    return out


def test_uneven_is_drawn_only_by_name():
    from recon.data.cli import _parser
    from recon.data.suite import SUITES

    assert KINDS == ("hh", "ho", "mixed", "occluded")  # what a suite without a kind cycles
    assert "uneven" in ALL_KINDS and "uneven" not in KINDS
    assert _parser().parse_args(["--out", "x", "--kind", "uneven"]).kind == "uneven"
    for name in ("synth-v3", "synth-v2"):
        splits = SUITES[name].splits
        assert splits["tune-uneven"].kind == splits["test-uneven"].kind == "uneven"
        assert splits["tune-uneven"].count == splits["test-uneven"].count == 24
        assert len({s.seed for s in splits.values()}) == len(splits)


def test_same_seed_gives_identical_bytes(tmp_path, body_model, suite):
    again = generate_suite(tmp_path, seed=SEED, count=COUNT, kind="uneven", model=body_model,
                           library=load_library(), version="v3")
    for first, second in zip(suite, again, strict=True):
        assert _files(first) == _files(second)
        for rel in _files(first):
            assert filecmp.cmp(first / rel, second / rel, shallow=False), (first.name, rel)


def test_fixture_covers_every_element(suite):
    notes = [n for f in suite for n in read_scene(f / "gt").meta["uneven"]]
    for label in ("kerb", "jump", "slope", "sitting", "riding"):
        assert any(n.startswith(label) for n in notes), (label, notes)


def test_people_stand_on_the_main_ground_beside_someone_off_it(suite):
    for folder in suite:
        gt = read_scene(folder / "gt")
        support = gt.meta["support"]
        people = gt.humans()
        assert len(people) >= 2, folder.name
        on_ground = [p.id for p in people if p.id in support["standing"]
                     and support["lift"][p.id] == 0.0]
        off = [p.id for p in people if p.id not in on_ground]
        assert on_ground and off, (folder.name, on_ground, off)
        assert set(support["lift"]) == {i.id for i in gt.instances}


def test_standing_soles_lie_on_their_level(suite):
    """A standing person's lowest point is on the main ground or, on a kerb, 0.15-0.5 m above
    it (measured on the meshes, along the ground's normal), as the kerb note says."""
    raised = 0
    for folder in suite:
        gt = read_scene(folder / "gt")
        support = gt.meta["support"]
        kerbs = _notes(gt, "kerb")
        for person in gt.humans():
            if person.id not in support["standing"]:
                continue
            lowest = float(_heights(gt, person).min())
            lift = support["lift"][person.id]
            assert abs(lowest - lift) < SOLE_TOLERANCE, (folder.name, person.id, lowest, lift)
            on_kerb = [height for height, ids in kerbs if person.id in ids]
            if lift:
                raised += 1
                assert on_kerb and abs(on_kerb[0] - lift) <= 0.005, (folder.name, person.id)
                assert 0.15 - SOLE_TOLERANCE <= lowest <= 0.5 + SOLE_TOLERANCE
            else:
                assert not on_kerb
    assert raised >= 2


def test_a_kerb_lifts_a_whole_group(suite):
    """Everything a kerb note names is lifted by its height, the objects' lowest points (a
    bench's legs, a bicycle's wheels) standing on the kerb."""
    for folder in suite:
        gt = read_scene(folder / "gt")
        for height, ids in _notes(gt, "kerb"):
            assert 0.15 <= height <= 0.5 and ids
            for inst in gt.instances:
                if inst.id in ids and inst.kind == "object":
                    lowest = float(_heights(gt, inst).min())
                    assert abs(lowest - height) < 0.01, (folder.name, inst.id, lowest)


def test_a_jumping_board_is_in_the_air_under_its_rider(suite):
    jumps = 0
    for folder in suite:
        gt = read_scene(folder / "gt")
        for height, ids in _notes(gt, "jump"):
            jumps += 1
            board = next(_by_id(gt, i) for i in ids if _by_id(gt, i).category == "skateboard")
            rider = next(_by_id(gt, i) for i in ids if _by_id(gt, i).kind == "human")
            lowest = float(_heights(gt, board).min())
            assert 0.2 - 0.005 <= lowest <= 0.5 + 0.005 and abs(lowest - height) < 0.01
            assert float(_heights(gt, rider).min()) > lowest  # standing on the deck
            assert _gap(rider, board) < TOUCH, folder.name
    assert jumps >= 1


def test_the_slope_tilts_the_ground_from_gravity(suite):
    slopes = 0
    for folder in suite:
        gt = read_scene(folder / "gt")
        support = gt.meta["support"]
        normal, up = np.asarray(support["ground"]["normal"]), np.asarray(support["gravity_up"])
        tilt = _angle_deg(normal, up)
        noted = _notes(gt, "slope")
        if noted:
            slopes += 1
            assert 0.0 < tilt <= 6.0 + 1e-6 and abs(tilt - noted[0][0]) < 0.06, (tilt, noted)
            # standing people stay upright: their bodies follow gravity, not the slope
            for person in gt.humans():
                if person.id in support["standing"]:
                    axis = np.asarray(person.meta["rotation"]) @ np.array([0.0, -1.0, 0.0])
                    assert _angle_deg(axis, up) < 1e-3, (folder.name, person.id)
        else:
            assert tilt < 1e-4, (folder.name, tilt)
    assert slopes >= 1


def test_sitters_and_riders_touch_their_seat(suite):
    for folder in suite:
        gt = read_scene(folder / "gt")
        for label in ("sitting", "riding"):
            for _, ids in _notes(gt, label):
                person = next(_by_id(gt, i) for i in ids if i.startswith("h"))
                seat = next(_by_id(gt, i) for i in ids if i.startswith("o"))
                assert _gap(person, seat) < TOUCH, (folder.name, label)
                assert person.id not in gt.meta["support"]["standing"]


def test_ground_truth_has_no_interpenetration(suite):
    from eval import metrics

    for folder in suite:
        scores = metrics.score_scene(read_scene(folder / "gt"), col_tol=0.005)
        assert not scores["n_colliding_H"] and not scores["n_colliding_HO"], folder.name
