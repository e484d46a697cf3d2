"""The simulated regressor's errors, in the units papers report them.

    python benchmarks/regressor_noise.py [--people 200] [--seed 0]

For people drawn as the benchmark draws them (phenotype ranges and pose presets of
``recon.data.templates``, any yaw), prints for each calibration (synth-v1, synth-v2) the
MPJPE after root alignment and the PA-MPJPE after Procrustes alignment (mm, the 17 COCO
keypoints, as 3DPW results are quoted) and the body-height error (cm). The synth-v2 target band
is in ``recon.data.regressor``'s docstring (SPIN 96.9 / 59.2, ROMP 91.3 / 54.9, HMR 2.0
70.0 / 44.5 mm).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from recon.bodies import BodyParams, load_body_model
from recon.bodies.poses import pose_preset
from recon.data.regressor import NOISE_V1, NOISE_V2, _matrix, simulate_regressor
from recon.data.templates import PHENOTYPE_RANGES
from recon.scene import Camera

PRESETS = ("standing", "walking", "sitting", "riding", "holding", "swinging")


def _body(model, pose: dict, phenotype: dict, rotation: np.ndarray):
    phen = torch.tensor([[phenotype.get(n, 0.5) for n in model.phenotype_names]],
                        dtype=torch.float32)
    pose_t = model.pose_from_dict({k: torch.tensor(v, dtype=torch.float32)
                                   for k, v in pose.items()})
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=pose_t, phenotype=phen), proxy=False)
    keypoints = body.keypoints[0].numpy().astype(np.float64) @ np.asarray(rotation).T
    verts = body.vertices[0].numpy()
    return keypoints, float(verts[:, 1].max() - verts[:, 1].min())


def _procrustes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` aligned to ``b`` by scale, rotation and translation."""
    ca, cb = a - a.mean(0), b - b.mean(0)
    u, s, vt = np.linalg.svd(ca.T @ cb)
    d = np.sign(np.linalg.det(u @ vt))
    rot = (u @ np.diag([1, 1, d]) @ vt).T
    scale = (s * np.array([1, 1, d])).sum() / (ca ** 2).sum()
    return scale * ca @ rot.T + b.mean(0)


def measure(model, noise, people: int, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    cam = Camera.default()
    mpjpe, pa, height = [], [], []
    for _ in range(people):
        phen = {k: float(rng.uniform(*r)) for k, r in PHENOTYPE_RANGES.items()}
        pose = {k: tuple(float(a) + float(rng.normal(0, 0.05)) for a in v)
                for k, v in pose_preset(str(rng.choice(PRESETS))).items()}
        rotation = _matrix(np.array([0.0, rng.uniform(-np.pi, np.pi), 0.0]))
        pred = simulate_regressor(model, rng, "h", pose, phen, rotation, (200, 100, 300, 400),
                                  (200, 100, 300, 400), cam, noise)
        true_kp, true_h = _body(model, pose, phen, rotation)
        pred_kp, _ = _body(model, pred.pose, pred.phenotype, _matrix(np.array(pred.rotation)))
        rest = {k: (0.0, 0.0, 0.0) for k in ("spine01",)}
        _, h_true = _body(model, rest, phen, np.eye(3))
        _, h_pred = _body(model, rest, pred.phenotype, np.eye(3))
        root_t, root_p = true_kp[[11, 12]].mean(0), pred_kp[[11, 12]].mean(0)
        mpjpe.append(np.linalg.norm((pred_kp - root_p) - (true_kp - root_t), axis=1).mean())
        pa.append(np.linalg.norm(_procrustes(pred_kp, true_kp) - true_kp, axis=1).mean())
        height.append(abs(h_pred - h_true))
        del true_h
    return {"MPJPE mm": 1000 * float(np.mean(mpjpe)), "PA-MPJPE mm": 1000 * float(np.mean(pa)),
            "height err cm": 100 * float(np.mean(height))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--people", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.set_num_threads(1)
    model = load_body_model("anny")
    for name, noise in (("synth-v1", NOISE_V1), ("synth-v2", NOISE_V2)):
        figures = measure(model, noise, args.people, args.seed)
        print(f"{name}: " + ", ".join(f"{k} {v:.1f}" for k, v in figures.items()))


if __name__ == "__main__":
    main()
