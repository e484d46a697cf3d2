"""Speed of the renderer on a scene of four posed anny bodies and two objects.

Prints medians (min/max) over ``--repeats`` runs after warm-up, for 1 and 2 torch threads:
silhouettes + depth maps of all six meshes, forward + backward to per-mesh translation,
rotation and scale, at 256 and 128 px (the posing and a silhouette + depth loss included);
the renderer alone, forward + backward of a fixed weighting of its outputs, side by side with
the hard-visibility pass alone (the floor), and their ratio; the same
with low-res body proxies; one object's 64 px silhouette crop forward + backward (what the
joint stage's ``sil`` term renders per object per step, dominated by per-call overhead); and a
shaded 512 px picture.

    ANNY_CACHE_DIR=$HOME/.cache/anny .venv/bin/python benchmarks/render.py --repeats 10
    python benchmarks/render.py --device cuda     # where a GPU is (timings synchronise it)
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import anny
import numpy as np
import roma
import torch
import trimesh

from recon.optimize.common import square_crop
from recon.render import RenderSettings, render_meshes, shade
from recon.render.hard import backend_name
from recon.scene import Camera

PLACES = ((-1.3, 0.1, 4.0), (-0.45, 0.15, 3.4), (0.45, 0.05, 4.6), (1.3, 0.1, 5.0))
LABELS = ("upperarm01.L", "upperarm01.R", "upperleg01.L", "upperleg01.R", "spine03")


def posed_bodies(topology: str | None) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Four slightly posed anny bodies in camera axes at PLACES: vertices list, faces."""
    model = (anny.Anny(topology=topology) if topology else anny.Anny()).to(torch.float32)
    generator = torch.Generator().manual_seed(0)
    pose = torch.eye(4).repeat(len(PLACES), model.bone_count, 1, 1)
    for label in LABELS:
        bone = model.bone_labels.index(label)
        rotvec = (torch.rand(len(PLACES), 3, generator=generator) - 0.5) * 0.8
        pose[:, bone, :3, :3] = roma.rotvec_to_rotmat(rotvec)
    with torch.no_grad():
        native = model(pose_parameters=pose)["vertices"]  # (4, V, 3) Z up, facing -Y
    # anny: Z up, facing -Y -> camera axes (y down, z forward), upright facing the camera:
    # (x, y, z)_cam = (x, -z, y)_anny (a rotation; (x, -z, -y) would mirror the body).
    camera_axes = torch.stack([native[..., 0], -native[..., 2], native[..., 1]], -1)
    bodies = [camera_axes[i] + torch.tensor(p) for i, p in enumerate(PLACES)]
    return bodies, model.faces


def objects() -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.3)  # 1,280 faces
    cylinder = trimesh.creation.cylinder(0.15, 0.9, sections=96).subdivide()  # 1,536 faces
    meshes = [(ball, (0.4, 0.6, 3.0)), (cylinder, (-0.9, 0.5, 3.2))]
    return ([torch.tensor(m.vertices, dtype=torch.float32) + torch.tensor(p) for m, p in meshes],
            [torch.tensor(m.faces) for m, _ in meshes])


_synchronise = lambda: None  # noqa: E731 - torch.cuda.synchronize when timing on CUDA


def timed(function, repeats: int, warmup: int = 3) -> tuple[list[float], list[float]]:
    """Wall-clock and process CPU milliseconds of ``repeats`` calls after ``warmup``."""
    for _ in range(warmup):
        function()
    wall, cpu = [], []
    for _ in range(repeats):
        _synchronise()
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        _synchronise()
        wall.append((time.perf_counter() - start) * 1e3)
        cpu.append((time.process_time() - start_cpu) * 1e3)
    return wall, cpu


def side_by_side(first, second, repeats: int, warmup: int = 3):
    """``timed`` for two functions called in turn, so that a slow spell of a shared machine
    falls on both alike."""
    for _ in range(warmup):
        first()
        second()
    out = ([], []), ([], [])
    for _ in range(repeats):
        for function, (wall, cpu) in ((first, out[0]), (second, out[1])):
            _synchronise()
            start, start_cpu = time.perf_counter(), time.process_time()
            function()
            _synchronise()
            wall.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.process_time() - start_cpu) * 1e3)
    return out


def ratio(a: tuple[list[float], list[float]], b: tuple[list[float], list[float]]) -> str:
    """The ratio of two timings' wall medians and of their minima."""
    return (f"{statistics.median(a[0]) / statistics.median(b[0]):.2f}x on the medians, "
            f"{min(a[0]) / min(b[0]):.2f}x on the minima")


def summary(times: tuple[list[float], list[float]]) -> str:
    """Wall median (min/max), and the CPU-time median: on a shared machine, wall time with
    one thread exceeds CPU time by the time spent waiting for a core."""
    wall, cpu = times
    return (f"median {statistics.median(wall):7.2f} ms  (min {min(wall):6.2f}, "
            f"max {max(wall):6.2f}, n={len(wall)});  cpu median {statistics.median(cpu):7.2f} ms")


class PoseFit:
    """One step of a fit: pose the meshes (the bodies batched, as one body model would),
    render, silhouette L2 + depth loss, backward to per-mesh translation, rotation, scale."""

    def __init__(self, bodies: list[torch.Tensor], body_faces: torch.Tensor,
                 objects: list[torch.Tensor], object_faces: list[torch.Tensor], camera: Camera):
        self.bodies = torch.stack(bodies)  # (4, V, 3)
        self.objects = objects
        self.faces = [body_faces] * len(bodies) + object_faces
        self.camera = camera
        self.body_centres = self.bodies.mean(1, keepdim=True)  # (4, 1, 3)
        self.object_centres = [v.mean(0) for v in objects]
        count = len(bodies) + len(objects)
        device = self.bodies.device
        self.translation = torch.zeros(count, 3, device=device, requires_grad=True)
        self.rotation = torch.zeros(count, 3, device=device, requires_grad=True)
        self.scale = torch.ones(count, device=device, requires_grad=True)
        with torch.no_grad():
            shifted = [v + torch.tensor([0.03, -0.02, 0.05], device=device) for v in self.rest()]
            self.target = render_meshes(shifted, self.faces, camera, with_depth=False).silhouette

    def rest(self) -> list[torch.Tensor]:
        return list(self.bodies.unbind(0)) + self.objects

    def posed(self) -> list[torch.Tensor]:
        rotations = roma.rotvec_to_rotmat(self.rotation)  # (B, 3, 3)
        n = len(self.bodies)
        bodies = (self.scale[:n, None, None]
                  * torch.bmm(self.bodies - self.body_centres, rotations[:n].transpose(1, 2))
                  + self.body_centres + self.translation[:n, None])  # (4, V, 3)
        objects = [self.scale[n + i] * ((v - c) @ rotations[n + i].T) + c + self.translation[n + i]
                   for i, (v, c) in enumerate(zip(self.objects, self.object_centres,
                                                  strict=True))]
        return list(bodies.unbind(0)) + objects

    def step(self) -> None:
        out = render_meshes(self.posed(), self.faces, self.camera)
        loss = (out.silhouette - self.target).square().sum()
        loss = loss + (out.depth * out.coverage).sum() * 1e-3
        loss.backward()
        for p in (self.translation, self.rotation, self.scale):
            p.grad = None

    def render_only(self) -> None:
        """The renderer's own forward + backward: the meshes as given (no posing), the
        gradient of a fixed weighting of the silhouettes and depths (no loss arithmetic)."""
        leaves = [v.detach().requires_grad_(True) for v in self.rest()]
        out = render_meshes(leaves, self.faces, self.camera)
        ((out.silhouette * self.target).sum() + (out.depth * self.target).sum()).backward()

    def hard_only(self) -> None:
        with torch.no_grad():
            render_meshes(self.rest(), self.faces, self.camera, with_depth=False,
                          with_silhouette=False)


class CropFit:
    """The joint stage's silhouette term for one object: the square crop camera around its
    image box (PHOSA's ``silhouette_resolution`` 64 px), silhouette only, L2 to a target,
    backward to its translation."""

    def __init__(self, vertices: torch.Tensor, faces: torch.Tensor, camera: Camera,
                 size: int = 64):
        with torch.no_grad():
            uv = vertices @ torch.as_tensor(camera.K, dtype=torch.float32,
                                            device=vertices.device).T
            uv = uv[:, :2] / uv[:, 2:]
        box = (*uv.min(0).values.tolist(), *uv.max(0).values.tolist())
        self.crop = square_crop([box], 0.3, camera, size)
        self.vertices, self.faces = vertices, faces
        self.translation = torch.zeros(3, device=vertices.device, requires_grad=True)
        with torch.no_grad():
            shift = torch.tensor([0.02, 0.0, 0.0], device=vertices.device)
            self.target = render_meshes([vertices + shift], faces,
                                        self.crop, with_depth=False).silhouette

    def step(self) -> None:
        out = render_meshes([self.vertices + self.translation], self.faces, self.crop,
                            with_depth=False)
        (out.silhouette - self.target).square().sum().backward()
        self.translation.grad = None


def shaded_timings(vertices: list[torch.Tensor], faces: list[torch.Tensor], camera: Camera,
                   repeats: int) -> None:
    numpy_v = [v.cpu().numpy() for v in vertices]  # as scene meshes come
    numpy_f = [f.cpu().numpy() for f in faces]
    colours = [(200, 80, 80), (80, 200, 80), (80, 80, 200), (200, 200, 80), (80, 200, 200),
               (200, 80, 200)]
    background = np.full((camera.height, camera.width, 3), 90, dtype=np.uint8)
    for supersample in (1, 2):
        times = timed(lambda s=supersample: shade(numpy_v, numpy_f, camera, colours,
                                                  background=background, supersample=s),
                      repeats)
        print(f"{camera.width}px shaded, supersample {supersample}  {summary(times)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--device", default="cpu", help="cpu (default) or cuda[:N]")
    args = parser.parse_args()
    device = torch.device(args.device)
    if device.type == "cuda":
        if not torch.cuda.is_available():
            parser.error(f"--device {args.device}: no CUDA device is available here")
        global _synchronise
        _synchronise = lambda: torch.cuda.synchronize(device)  # noqa: E731

    def on(tensors):
        return [t.to(device) for t in tensors]

    bodies, body_faces = posed_bodies(None)
    proxies, proxy_faces = posed_bodies("notoes_collapse5pc")
    object_vertices, object_faces = objects()
    bodies, proxies = on(bodies), on(proxies)
    body_faces, proxy_faces = body_faces.to(device), proxy_faces.to(device)
    object_vertices, object_faces = on(object_vertices), on(object_faces)
    full_v, full_f = bodies + object_vertices, [body_faces] * 4 + object_faces
    print(f"meshes: {[len(v) for v in full_v]} vertices, {[len(f) for f in full_f]} faces; "
          f"proxies {len(proxies[0])} vertices, {len(proxy_faces)} faces")
    print(f"device: {device}; backend: {backend_name(RenderSettings(), device)}; "
          f"default torch threads {torch.get_num_threads()}; machine shared, timings noisy")
    image_camera = Camera.default(640, 640)
    for threads in args.threads:
        torch.set_num_threads(threads)
        print(f"\n== torch threads: {torch.get_num_threads()}")
        for size in (256, 128):
            camera = image_camera.scaled_to(size)
            fit = PoseFit(bodies, body_faces, object_vertices, object_faces, camera)
            print(f"{size}px sil+depth fwd+bwd       {summary(timed(fit.step, args.repeats))}")
            alone, floor = side_by_side(fit.render_only, fit.hard_only, args.repeats)
            print(f"{size}px render alone fwd+bwd    {summary(alone)}")
            print(f"{size}px hard visibility only    {summary(floor)}")
            print(f"{size}px render alone / hard     {ratio(alone, floor)} (interleaved)")
            proxy_fit = PoseFit(proxies, proxy_faces, object_vertices, object_faces, camera)
            print(f"{size}px proxies fwd+bwd         "
                  f"{summary(timed(proxy_fit.step, args.repeats))}")
        crop = CropFit(object_vertices[0], object_faces[0], image_camera)
        print(f"64px object crop sil fwd+bwd   {summary(timed(crop.step, args.repeats))}")
        shaded_timings(full_v, full_f, image_camera.scaled_to(512), args.repeats)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak resident memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
