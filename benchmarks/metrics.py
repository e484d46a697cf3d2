"""Time to score one scene: 3 full-resolution people + 2 objects at 640x480.

    ANNY_CACHE_DIR=$HOME/.cache/anny python benchmarks/metrics.py [--repeats 5] [--bodies anny]

People are anny's default body (13,718 vertices, 27,420 faces) in its rest pose, or dense
icospheres of a similar size with ``--bodies icosphere``; neighbours' arms overlap, so the
human-human pairs collide. Objects are an icosphere (1,280 faces) and a capsule. Visible
masks come from a z-buffer of the meshes. Prints the median, min and max wall time of
``score_scene``, its CPU time (steadier on a shared machine) and the peak resident memory
of the process.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np
import trimesh

from eval.metrics import score_scene_detailed
from eval.metrics.raycast import RayMesh, depth_map
from recon.scene import Camera, Instance, Scene

# anny is Z-up and faces -Y; (x, y, z) -> (x, -z, y) is a rotation that stands it upright in
# the camera frame (y down) facing the camera.
_ANNY_TO_CAMERA = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def body_meshes(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) vertices and (F, 3) faces of one body, centred, upright in the camera frame."""
    if kind == "anny":
        import anny
        import torch

        model = anny.Anny().to(dtype=torch.float32)
        with torch.no_grad():
            vertices = model()["vertices"][0].numpy().astype(np.float64)
        vertices = vertices @ _ANNY_TO_CAMERA.T
        return vertices, model.faces.numpy().astype(np.int64)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=1.0)  # 10,242 vertices
    sphere = trimesh.Trimesh(sphere.vertices * [0.5, 0.85, 0.15], sphere.faces)
    return np.asarray(sphere.vertices), np.asarray(sphere.faces)


def build_scene(bodies: str) -> Scene:
    camera = Camera.default(640, 480)
    vertices, faces = body_meshes(bodies)
    instances = []
    for k, (x, z) in enumerate([(-0.85, 3.6), (0.0, 3.66), (0.85, 3.6)]):
        instances.append(Instance(f"person_{k}", "human", "person",
                                  (vertices + [x, 0.0, z]).astype(np.float32), faces))
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.22)
    bat = trimesh.creation.capsule(height=0.8, radius=0.04, count=[32, 32])
    bat.apply_transform(trimesh.transformations.rotation_matrix(1.2, [0, 0, 1]))
    for iid, mesh, at in [("ball", ball, [0.45, 0.55, 3.3]), ("bat", bat, [-0.5, 0.0, 3.5])]:
        instances.append(Instance(iid, "object", "sports_ball" if iid == "ball" else "bat",
                                  (mesh.vertices + at).astype(np.float32),
                                  np.asarray(mesh.faces, dtype=np.int64)))
    depths = np.stack([depth_map(RayMesh.from_arrays(i.vertices, i.faces), camera)
                       for i in instances])  # (N, H, W)
    nearest = np.argmin(depths, axis=0)
    covered = np.isfinite(depths.min(axis=0))
    for k, inst in enumerate(instances):
        inst.mask = covered & (nearest == k)
    return Scene(camera=camera, instances=instances)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--bodies", choices=["anny", "icosphere"], default="anny")
    args = parser.parse_args()
    scene = build_scene(args.bodies)
    sizes = ", ".join(f"{i.id} {len(i.vertices)}v/{len(i.faces)}f" for i in scene.instances)
    print(f"scene: {sizes}; image {scene.camera.width}x{scene.camera.height}")
    rss_before_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    times, cpu_times, result = [], [], None
    for _ in range(args.repeats):
        start, cpu_start = time.perf_counter(), time.process_time()
        result = score_scene_detailed(scene)
        times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu_start)
    m = result.metrics
    print(f"pairs: H {m['n_pairs_H']}, HO {m['n_pairs_HO']}; E_H-col {m['E_H-col']}, "
          f"E_HO-col {m['E_HO-col']}, E_H-depth {m['E_H-depth']}, E_HO-depth {m['E_HO-depth']}")
    for pair in result.pairs:
        print(f"  {pair.a}-{pair.b}: collides {pair.collides}, inside {pair.n_inside}, "
              f"pen {pair.mean_pen_cm:.2f}/{pair.max_pen_cm:.2f} cm, vol {pair.volume_cm3:.0f} "
              f"cm3, contested {pair.contested}, wrong {pair.wrong}")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"score_scene over {args.repeats} runs: median {statistics.median(times):.3f} s, "
          f"min {min(times):.3f} s, max {max(times):.3f} s; peak RSS {peak_mb:.0f} MB "
          f"({rss_before_mb:.0f} MB before scoring, with the scene built)")
    print(f"CPU time per run: median {statistics.median(cpu_times):.3f} s, "
          f"min {min(cpu_times):.3f} s, max {max(cpu_times):.3f} s")


if __name__ == "__main__":
    main()
