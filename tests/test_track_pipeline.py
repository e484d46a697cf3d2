"""Recordings of real `recon-run` jobs read back with RrdReader: ground truth, the
initialisation ghost, each stage's meshes on its own entity path and timeline, the choices as
annotations — also when a stage is served from the stage cache (a second job with the same
inputs), whose recording must still hold that stage's meshes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent
STAGES = ("humans", "joint")


def run(args: list[str], cwd: Path, env: dict) -> None:
    done = subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    work = tmp_path_factory.mktemp("track")
    env = {**os.environ, "RECON_CACHE_DIR": str(work / "cache"), "OMP_NUM_THREADS": "1"}
    run(["recon-synth", "--out", str(work / "suite"), "--seed", "2", "--count", "1",
         "--kind", "mixed"], work, env)
    (scene,) = [p.name for p in (work / "suite").iterdir()]
    out = {}
    for name in ("first", "again"):  # same inputs and settings: "again" reuses the stages
        run(["recon-run", "+experiment=smoke", f"data.root={work / 'suite'}", "tracker=rerun",
             "tracker.log_every=1", f"hydra.run.dir={work / name}"], work, env)
        out[name] = work / name
    return scene, out


def entities(path: Path) -> dict[str, dict]:
    """entity path -> {"static": rows, "temporal": rows, "timelines": set}."""
    found: dict[str, dict] = defaultdict(lambda: {"static": 0, "temporal": 0,
                                                  "timelines": set()})
    for chunk in RrdReader(path).stream():
        entry = found[chunk.entity_path]
        entry["static" if chunk.is_static else "temporal"] += chunk.num_rows
        entry["timelines"] |= set(chunk.timeline_names)
    return found


def stage_meta(job: Path, scene: str) -> dict[str, dict]:
    records = json.loads((job / "scenes" / scene / "stages.json").read_text())
    return {r["name"]: r.get("meta") or {} for r in records}


def gt_ids(work: Path, scene: str) -> list[str]:
    doc = json.loads((work / "suite" / scene / "gt" / "scene.json").read_text())
    return [(("humans" if i["kind"] == "human" else "objects"), i["id"])
            for i in doc["instances"]]


@pytest.mark.parametrize("name", ["first", "again"])
def test_recording_has_ground_truth_init_ghost_and_per_stage_meshes(jobs, name):
    scene, out = jobs
    path = out[name] / "recordings" / f"{scene}.rrd"
    done = subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    found = entities(path)
    meta = stage_meta(out[name], scene)
    assert bool(meta["joint"].get("cached")) == (name == "again")
    assert bool(meta["humans"].get("cached")) == (name == "again")
    assert bool(meta["objects"].get("cached_fits")) == (name == "again")  # all candidates kept
    for group, instance in gt_ids(out[name].parent, scene):
        assert found[f"/world/ground_truth/{group}/{instance}"]["static"] >= 1
    result = json.loads((out[name] / "scenes" / scene / "init" / "scene.json").read_text())
    ids = [("humans" if i["kind"] == "human" else "objects", i["id"])
           for i in result["instances"]]
    assert any(g == "humans" for g, _ in ids) and any(g == "objects" for g, _ in ids)
    for group, instance in ids:
        assert found[f"/world/init/{group}/{instance}"]["static"] >= 1  # the ghost
        assert f"/world/{group}/{instance}" in found  # the live mesh beside it
        if group == "objects":
            assert f"/annotations/objects/{instance}" in found  # its occluder subset
            # every candidate's fitted pose and score, and the winner: also when cached
            assert f"/annotations/objects/{instance}/chosen_subset" in found
            fits = sorted(e for e in found if e.startswith(f"/world/subsets/{instance}/"))
            assert f"/world/subsets/{instance}/subset_0" in fits
            for entity in fits:
                n = entity.rsplit("/", 1)[-1]
                assert found[entity]["static"] >= 1
                assert f"/annotations/objects/{instance}/{n}/fit" in found
                if n != "subset_0":
                    assert f"/objects/{instance}/{n}/inpainted" in found
    for stage in STAGES:
        for group, instance in ids:
            if stage == "humans" and group == "objects":
                continue  # the human stage moves people only
            entry = found[f"/world/stages/{stage}/{group}/{instance}"]
            assert entry["temporal"] >= 1, (stage, instance)
            assert f"{stage}_iteration" in entry["timelines"]
            other = [s for s in STAGES if s != stage][0]
            assert f"{other}_iteration" not in entry["timelines"]
    if name == "again":
        assert "/annotations/stages/joint/cache" in found
    if meta["joint"].get("depth_search"):
        assert "/annotations/stages/joint/depth_search" in found
    if meta["joint"].get("occluder_push"):
        assert "/annotations/stages/joint/occluder_push" in found


def test_a_cached_stage_replays_every_stored_mesh(jobs):
    scene, out = jobs
    first = entities(out["first"] / "recordings" / f"{scene}.rrd")
    again = entities(out["again"] / "recordings" / f"{scene}.rrd")
    stage_paths = [e for e in first if e.startswith("/world/stages/")]
    assert stage_paths
    for entity in stage_paths:
        assert again[entity]["temporal"] == first[entity]["temporal"], entity
