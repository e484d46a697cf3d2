"""How far people's placement can get from the regressor's by depth evidence alone: bounds.

    python benchmarks/people_bound.py JOB:SCENES [JOB:SCENES ...] [--touch 0.05]
        [--spread rms|robust]

JOB is a ``recon-run`` job folder: its ``scenes/<scene>/init`` holds the regressor's people and
the object stage's fits, before any coherence stage. SCENES holds the same scenes with their
ground truth (``<scene>/gt``; a built-in split is ``$RECON_CACHE_DIR/suites/synth-v3/<split>``).
Every person matched to the truth has its centroid error split along the true viewing ray
(relative depth error ``e_p = along / z``) and across it. Three placements are scored, each
person's error with the across part unchanged:

- ``regressor``: as given;
- ``contact fusion``: the person's relative depth error fused, by inverse variance, with that
  of every object it truly touches (true meshes within ``--touch``), the object's error taken
  from its stage-2 fit: the best any contact reasoning can do with these fits, given the true
  contacts and the two error spreads (measured here over all people / objects: their RMS, or
  with ``--spread robust`` 1.4826 x the median absolute error, which trusts the objects more
  and lets their catastrophes through);
- ``perfect depth``: the along part removed, the ceiling of any method that moves people
  along their rays.

Printed: each placement's people error (the mean over each scene's people, then the mean and
median over scenes, as the reports tally it; and over people), and how many people have a true
contact. A target that asks for more than ``contact fusion`` gives cannot be met by
person-object coherence on this benchmark.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from eval.metrics.ground_truth import match_instances, surface_centroid
from recon.scene_io import read_scene


def _split(pred, gt) -> tuple[float, float, float]:
    """(relative depth error along the true ray, across-ray error in m, true depth in m)."""
    cp = surface_centroid(pred.vertices, pred.faces)
    cg = surface_centroid(gt.vertices, gt.faces)
    z = float(np.linalg.norm(cg))
    d = cp - cg
    along = float(d @ (cg / z))
    return along / z, float(np.linalg.norm(d - along * cg / z)), z


def scene_rows(job: Path, scenes: Path, touch: float) -> tuple[list[dict], list[float]]:
    """Per person of every scene: its split error and the objects it truly touches' relative
    depth errors; and every matched object's relative depth error."""
    people, objects = [], []
    for folder in sorted((job / "scenes").iterdir()):
        if not (folder / "init" / "scene.json").is_file():
            continue
        if not (scenes / folder.name / "gt" / "scene.json").is_file():
            raise SystemExit(f"people_bound: {scenes / folder.name / 'gt'}: no ground truth "
                             f"for the job's scene {folder.name}")
        gt = read_scene(scenes / folder.name / "gt", load_image=False)
        matches = match_instances(read_scene(folder / "init", load_image=False), gt)
        errs = {}
        for m in matches:
            if m.pred.kind != "human":
                e, _, _ = _split(m.pred, m.gt)
                errs[m.gt.id] = e
                objects.append(e)
        for m in matches:
            if m.pred.kind != "human":
                continue
            e, across, z = _split(m.pred, m.gt)
            tree = cKDTree(m.gt.vertices)
            touched = [errs[g.id] for g in gt.instances
                       if g.kind != "human" and g.id in errs
                       and float(tree.query(g.vertices, k=1)[0].min()) < touch]
            people.append({"scene": folder.name, "e": e, "across": across, "z": z,
                           "touched": touched})
    return people, objects


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", metavar="JOB:SCENES")
    parser.add_argument("--touch", type=float, default=0.05,
                        help="true contact: meshes within this many metres (default 0.05)")
    parser.add_argument("--spread", choices=("rms", "robust"), default="rms",
                        help="each kind's relative depth error spread for the fusion weights")
    args = parser.parse_args()
    people, objects = [], []
    for pair in args.pairs:
        job, _, scenes = pair.partition(":")
        if not (Path(job) / "scenes").is_dir():
            parser.error(f"{pair}: {job} is not a recon-run job folder (no scenes/ in it)")
        if not scenes or not Path(scenes).expanduser().is_dir():
            parser.error(f"{pair}: expected JOB:SCENES, SCENES a folder of the scenes with "
                         f"their gt/ (got {scenes!r})")
        p, o = scene_rows(Path(job), Path(scenes).expanduser(), args.touch)
        people += [{**r, "scene": f"{job}/{r['scene']}"} for r in p]
        objects += o
    if not people:
        parser.error("no person matched to the truth in the jobs' init scenes")
    def spread(errors) -> float:
        if not len(errors):
            return float("inf")
        if args.spread == "rms":
            return float(np.sqrt(np.mean(np.square(errors))))
        return 1.4826 * float(np.median(np.abs(errors)))

    s_p, s_o = spread([r["e"] for r in people]), spread(objects)
    rows = []
    for r in people:
        w = [1 / s_p ** 2] + [1 / s_o ** 2] * len(r["touched"])
        fused = float(np.dot(w, [r["e"], *r["touched"]]) / sum(w))
        for name, e in (("regressor", r["e"]), ("contact fusion", fused), ("perfect depth", 0.0)):
            rows.append({"scene": r["scene"], "placement": name,
                         "error": float(np.hypot(e * r["z"], r["across"]))})
    table = pd.DataFrame(rows)
    touching = sum(bool(r["touched"]) for r in people)
    print(f"{len(people)} people, {touching} with a true contact; relative depth error spread "
          f"({args.spread}): people {s_p:.3f}, objects {s_o:.3f} ({len(objects)})")
    per_scene = table.groupby(["placement", "scene"])["error"].mean()
    base = per_scene["regressor"]
    print(f"{'placement':<16} {'scenes: mean':>12} {'median':>8} {'vs regressor':>13} "
          f"{'people: mean':>13} {'median':>8}")
    for name in ("regressor", "contact fusion", "perfect depth"):
        s = per_scene[name]
        p = table[table.placement == name]["error"]
        print(f"{name:<16} {s.mean():>12.3f} {s.median():>8.3f} "
              f"{100 * (s.median() / base.median() - 1):>+12.1f}% {p.mean():>13.3f} "
              f"{p.median():>8.3f}")


if __name__ == "__main__":
    main()
