"""How each stage-moved person stands against the truth: along its viewing ray or across it.

    python benchmarks/people_moves.py JOB:SCENES [JOB:SCENES ...] [--csv OUT]

JOB is a ``recon-run`` job folder (its ``scenes/<scene>/{init,result}``), SCENES the folder of
the same scenes with their ground truth (``<scene>/gt``; a built-in split is
``$RECON_CACHE_DIR/suites/synth-v3/<split>``). Every person matched to the truth in both the
initial (regressor) and the final scene is split into its centroid error along the true
viewing ray (signed: + farther) and across it; printed: means and medians of each, how many
people got better or worse by more than 1 cm, and how many depth moves went toward the truth
(or past it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from eval.metrics.ground_truth import match_instances, surface_centroid
from recon.scene_io import read_scene


def people_rows(job: Path, scenes: Path) -> list[tuple]:
    rows = []
    for folder in sorted((job / "scenes").iterdir()):
        if not (folder / "result" / "scene.json").is_file():
            continue
        gt = read_scene(scenes / folder.name / "gt", load_image=False)
        for stage in ("init", "result"):
            for m in match_instances(read_scene(folder / stage, load_image=False), gt):
                if m.pred.kind != "human":
                    continue
                cp = surface_centroid(m.pred.vertices, m.pred.faces)
                cg = surface_centroid(m.gt.vertices, m.gt.faces)
                ray = cg / np.linalg.norm(cg)
                d = cp - cg
                along = float(d @ ray)
                rows.append((folder.name, m.gt.id, stage, along,
                             float(np.linalg.norm(d - along * ray))))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", metavar="JOB:SCENES")
    parser.add_argument("--csv", help="write every person's figures here")
    args = parser.parse_args()
    rows = []
    for pair in args.pairs:
        job, _, scenes = pair.partition(":")
        rows += people_rows(Path(job), Path(scenes).expanduser())
    table = pd.DataFrame(rows, columns=["scene", "person", "stage", "along", "across"])
    wide = table.pivot_table(index=["scene", "person"], columns="stage",
                             values=["along", "across"]).dropna()
    print(f"{len(wide)} people matched in both the initial and the final scene")
    for name in ("along", "across"):
        a, b = wide[(name, "init")], wide[(name, "result")]
        a, b = (a.abs(), b.abs()) if name == "along" else (a, b)
        print(f"{name:6s} (m)  initial {a.mean():.3f} / {np.median(a):.3f}   final "
              f"{b.mean():.3f} / {np.median(b):.3f}   (mean / median)   better "
              f"{int((b < a - 0.01).sum())}, worse {int((b > a + 0.01).sum())}")
    a, b = wide[("along", "init")], wide[("along", "result")]
    moved = (b - a).abs() > 0.01
    toward = moved & (np.sign(b - a) == -np.sign(a))
    past = moved & (np.sign(b) != np.sign(a))
    print(f"depth moves over 1 cm: {int(moved.sum())}; toward the truth {int(toward.sum())} "
          f"(past it {int(past.sum())})")
    if args.csv:
        wide.columns = [f"{a}_{b}" for a, b in wide.columns]
        wide.to_csv(args.csv)


if __name__ == "__main__":
    main()
