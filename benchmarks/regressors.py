"""Speed of reading a regressor's people: ``read_people`` on a 4-person ROMP file without SMPL
model files (anny fitted to the 71 joints), wall time per call and peak memory.

    ANNY_CACHE_DIR=~/.cache/anny python benchmarks/regressors.py --repeats 3 --threads 1
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def write_romp_file(path: Path, model, width: int, height: int) -> None:
    """Four posed anny people as ROMP's ``results`` npz (71-joint layout, cam_trans, pj2d)."""
    from recon.bodies import BodyParams, pose_preset
    from recon.inputs.regressors.anny_fit import target_points
    from recon.inputs.regressors.joint_sets import ROMP_71
    from recon.inputs.regressors.romp import romp_camera

    names = ["standing", "sitting", "walking", "holding"]
    pose = torch.cat([model.pose_from_dict(pose_preset(n)) for n in names])
    phen = torch.tensor([[0.3, 0.6, 0.5, 0.5, 0.7, 0.5], [0.8, 0.5, 0.4, 0.6, 0.4, 0.5],
                         [0.5, 0.7, 0.6, 0.4, 0.5, 0.5], [0.1, 0.55, 0.5, 0.5, 0.9, 0.5]])
    trans = torch.tensor([[-1.2, 0.3, 5.0], [-0.4, 0.4, 6.0], [0.4, 0.3, 5.5], [1.2, 0.3, 6.5]])
    rot = torch.tensor([[0.0, 0.3, 0.0], [0.0, -0.2, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])
    with torch.no_grad():
        body = model(BodyParams(pose=pose, phenotype=phen, rotation=rot, translation=trans),
                     proxy=False)
        points = target_points(model)(body).double().numpy()  # (4, 26, 3)
    joints = np.repeat(trans.double().numpy()[:, None], 71, axis=1)
    for i, slot in enumerate(ROMP_71):
        joints[:, slot] = points[:, i]
    cam = romp_camera(width, height)
    pix = cam.f * joints[..., :2] / joints[..., 2:] + [cam.cx, cam.cy]
    cam_trans = trans.double().numpy()
    np.savez(path, results={"smpl_thetas": np.zeros((4, 72)), "smpl_betas": np.zeros((4, 10)),
                            "cam_trans": cam_trans, "joints": joints - cam_trans[:, None],
                            "pj2d_org": pix, "center_confs": np.full((4, 1), 0.9)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from recon.bodies import load_body_model
    from recon.inputs.regressors import read_people
    from recon.inputs.regressors.anny_fit import FitSettings
    from recon.scene import Camera

    start = time.perf_counter()
    model = load_body_model("anny", device=args.device)
    print(f"device {args.device}, torch threads {torch.get_num_threads()}, "
          f"anny load {time.perf_counter() - start:.2f} s, fit {FitSettings()}")
    camera = Camera.default(640, 480)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "photo.npz"
        write_romp_file(path, model, camera.width, camera.height)
        times, rmse = [], []
        for _ in range(args.repeats):
            start = time.perf_counter()
            humans, _ = read_people(path, "romp", camera, device=args.device)
            times.append(time.perf_counter() - start)
            rmse.append(max(h.extra["fit_rmse_m"] for h in humans))
    print(f"read_people, ROMP, 4 people, anny fit: median {statistics.median(times):.2f} s "
          f"(min {min(times):.2f}, max {max(times):.2f}, {args.repeats} runs); worst fit RMS "
          f"{100 * max(rmse):.2f} cm; peak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
