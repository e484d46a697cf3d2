"""Speed of penetration-grid construction and of the scene collision loss.

Prints medians (min / max) over repeats for: the grid of a box, of a 615-vertex anny proxy and of
the 27k-face anny body at 32^3 and 64^3; and the collision loss forward + backward for a scene of
4 proxies and 2 objects (all ordered pairs). Also the torch thread count and peak RSS.

    ANNY_CACHE_DIR=$HOME/.cache/anny python benchmarks/sdf.py [--threads 1] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import anny
import roma
import torch
import trimesh

from recon.losses import PlacedGrid, scene_collision, sdf_grid


def timed(fn, repeats: int) -> tuple[float, float, float, float]:
    """Wall-clock median, min, max and the median process CPU time, in seconds."""
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), min(wall), max(wall), statistics.median(cpu)


def show(label: str, stats: tuple[float, float, float, float], extra: str = "") -> None:
    med, lo, hi, cpu = (1000 * x for x in stats)
    print(f"{label:<58} {med:8.1f} ms (min {lo:.1f}, max {hi:.1f}; cpu {cpu:.1f}) {extra}")


def body(topology: str | None) -> tuple[torch.Tensor, torch.Tensor]:
    model = (anny.Anny(topology=topology) if topology else anny.Anny()).to(torch.float32)
    with torch.no_grad():
        vertices = model()["vertices"][0]
    return vertices, model.get_triangular_faces()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, "
          f"repeats {args.repeats}, load average {os.getloadavg()[0]:.1f}")

    box = trimesh.creation.box((0.6, 0.4, 0.3))
    meshes = {
        "box (12 faces)": (torch.tensor(box.vertices, dtype=torch.float32),
                           torch.tensor(box.faces)),
        "anny proxy notoes_collapse5pc": body("notoes_collapse5pc"),
        "anny full body": body(None),
    }
    for name, (v, f) in meshes.items():
        for g in (32, 64):
            sdf_grid(v, f, g)  # warm-up
            grid_stats = timed(lambda v=v, f=f, g=g: sdf_grid(v, f, g), args.repeats)
            inside = int((sdf_grid(v, f, g).phi > 0).sum())
            show(f"grid {g}^3 {name} ({len(v)} v / {len(f)} f)", grid_stats,
                 f"[{inside} inside nodes]")

    proxy_v, proxy_f = meshes["anny proxy notoes_collapse5pc"]
    obj = trimesh.creation.box((0.5, 0.4, 0.3)).subdivide().subdivide().subdivide()
    obj_v, obj_f = torch.tensor(obj.vertices, dtype=torch.float32), torch.tensor(obj.faces)
    proxy_grid, obj_grid = sdf_grid(proxy_v, proxy_f), sdf_grid(obj_v, obj_f)
    g = torch.Generator().manual_seed(0)
    n_h, n_o = 4, 2
    rotvec = (torch.randn(n_h + n_o, 3, generator=g) * 0.2).requires_grad_(True)
    trans = torch.tensor([[0.5 * k - 0.9, 0.0, 3.0 + 0.1 * k] for k in range(n_h)]
                         + [[-0.4, 0.2, 3.1], [0.4, 0.3, 3.2]]).requires_grad_(True)
    scale = torch.ones(n_h + n_o, requires_grad=True)

    def step() -> float:
        rot = roma.rotvec_to_rotmat(rotvec)  # (N, 3, 3)
        placed, verts = [], []
        for k in range(n_h + n_o):
            grid, v = (proxy_grid, proxy_v) if k < n_h else (obj_grid, obj_v)
            placed.append(PlacedGrid(grid, rot[k], trans[k], scale[k]))
            verts.append(scale[k] * v @ rot[k].T + trans[k])
        total = scene_collision(placed, verts, rho=0.2).total
        total.backward()
        return float(total.detach())

    print(f"scene loss = {step():.3f} ({n_h} proxies x {len(proxy_v)} v, {n_o} objects x "
          f"{len(obj_v)} v, all ordered pairs)")
    show("collision forward + backward", timed(step, max(args.repeats, 20)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MiB")


if __name__ == "__main__":
    main()
