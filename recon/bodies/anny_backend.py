"""The anny body model (13,718-vertex mesh, 104-bone rig) with its watertight low-resolution
proxy (``notoes_collapse5pc``: 615 vertices, 1,226 faces, the same rig, posed identically).

Cache: anny keeps its built model data in a cache folder, ``cache_dir`` or else the
``ANNY_CACHE_DIR`` environment variable (anny's own default: ``~/.cache/anny``). With the full
model's cache present, the proxy's first build reads it and adds about 20 MB (~7 s once);
later loads take well under a second. Nothing is downloaded.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

import numpy as np
import torch

from recon.bodies.parts import PartBones, derive_part_vertices, palm_direction
from recon.bodies.transform import ANNY_TO_BODY, change_rotmat_frame, rotation_matrix
from recon.bodies.types import COCO_KEYPOINT_NAMES, BodyParams, PosedBody, pose_tensor_from_dict
from recon.errors import input_error

PROXY_TOPOLOGY = "notoes_collapse5pc"


def _side_bones(side: str, prefixes: tuple[str, ...], bone_names: tuple[str, ...]) -> tuple:
    return tuple(b for b in bone_names if b.endswith(f".{side}") and b.startswith(prefixes))


def anny_part_bones(bone_names: tuple[str, ...]) -> PartBones:
    hand, foot = ("wrist", "metacarpal", "finger"), ("foot", "toe")
    return PartBones(
        left_hand=_side_bones("L", hand, bone_names),
        right_hand=_side_bones("R", hand, bone_names),
        left_foot=_side_bones("L", foot, bone_names),
        right_foot=_side_bones("R", foot, bone_names),
        hips=("root", "spine05", "pelvis.L", "pelvis.R", "upperleg01.L", "upperleg01.R"),
        spine=("spine04", "spine03", "spine02", "spine01"),
    )


@contextlib.contextmanager
def _anny_cache(cache_dir: str | Path | None):
    """Point anny at ``cache_dir`` (or ANNY_CACHE_DIR) for the duration, under a file lock so
    that parallel processes never build or read a half-written cache entry."""
    import anny.paths

    previous = anny.paths.get_anny_cache_path()
    chosen = Path(cache_dir or os.environ.get("ANNY_CACHE_DIR") or previous).expanduser()
    chosen.mkdir(parents=True, exist_ok=True)
    anny.paths.set_anny_cache_path(chosen)
    try:
        try:
            lock = open(chosen / "recon-build.lock", "w")
        except OSError:  # a read-only cache: nothing will be written, no lock needed
            lock = None
        with lock or contextlib.nullcontext():
            if lock is not None:
                fcntl.flock(lock, fcntl.LOCK_EX)
            yield chosen
    finally:
        anny.paths.set_anny_cache_path(previous)


class AnnyBody:
    """anny behind the BodyModel protocol; see ``recon.bodies`` for the conventions."""

    name = "anny"

    def __init__(
        self,
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
        cache_dir: str | Path | None = None,
        proxy_topology: str = PROXY_TOPOLOGY,
    ):
        import warp

        warp.config.quiet = True  # anny's skinning starts warp; keep its banner off stdout
        warp.config.log_level = warp.LOG_WARNING
        import anny

        self.device = torch.device(device)
        self.dtype = dtype
        with _anny_cache(cache_dir):
            self._full = anny.Anny().to(device=self.device, dtype=dtype)
            self._proxy = anny.Anny(topology=proxy_topology).to(device=self.device, dtype=dtype)
        if list(self._proxy.bone_labels) != list(self._full.bone_labels):
            raise input_error(
                "anny", "proxy_topology", proxy_topology, "a topology on the same rig"
            )
        self._keypoints = anny.KeypointsRegressor.coco(self._full, labels=list(COCO_KEYPOINT_NAMES))
        self._to_body = torch.tensor(ANNY_TO_BODY, dtype=dtype, device=self.device)
        self.bone_names: tuple[str, ...] = tuple(self._full.bone_labels)
        self.bone_parents: tuple[int, ...] = tuple(int(p) for p in self._full.bone_parents)
        self.phenotype_names: tuple[str, ...] = tuple(self._full.phenotype_labels)
        self.keypoint_names = COCO_KEYPOINT_NAMES
        self.faces = self._full.get_triangular_faces().to(self.device)
        self.proxy_faces = self._proxy.get_triangular_faces().to(self.device)
        self.part_vertices, self.proxy_part_vertices = self._derive_parts()

    def keypoint_regressor(self, labels: list[str]):
        """anny's shipped COCO keypoint regressor for ``labels`` (COCO-17 plus
        ``left/right_big_toe``, ``left/right_small_toe``, ``left/right_heel``): a callable
        (B, V, 3) full-mesh vertices in any frame -> (B, K, 3) keypoints in that frame."""
        import anny

        regressor = anny.KeypointsRegressor.coco(self._full, labels=list(labels))
        return lambda vertices: regressor({"vertices": vertices})

    def keypoint_articulation(self, labels: list[str], vertices: tuple[int, ...] = (),
                              min_weight: float = 1e-4):
        """A fast stand-in for ``articulate`` when only keypoints and joints are needed: a
        callable (pose (B, J, 3), phenotype (B, P)) -> ((B, K, 3) body-frame keypoints of
        ``labels`` followed by the full-mesh ``vertices``, (B, J, 3) joints). It blends and
        skins only the vertices that the keypoint regressor weights by more than
        ``min_weight`` (weights renormalised per keypoint; about 1,200 of the 13,718 vertices
        at 1e-4, keypoints within a millimetre)."""
        import copy

        import anny

        dense = anny.KeypointsRegressor.coco(self._full, labels=list(labels))
        weights = dense.regression_weights.to(self.device, self.dtype)  # (K, V)
        weights = torch.where(weights.abs() > min_weight, weights, torch.zeros_like(weights))
        picked = torch.zeros(len(vertices), weights.shape[1], dtype=self.dtype,
                             device=self.device)
        picked[torch.arange(len(vertices)), torch.tensor(vertices, dtype=torch.long)] = 1.0
        weights = torch.cat([weights, picked])
        support = torch.nonzero(weights.abs().sum(0) > 0)[:, 0]  # (S,)
        weights = weights[:, support]
        weights = weights / weights.sum(dim=1, keepdim=True)
        sparse = copy.deepcopy(self._full)
        for name in ("template_vertices", "vertex_bone_weights", "vertex_bone_indices",
                     "base_mesh_vertex_indices"):
            setattr(sparse, name, getattr(sparse, name)[support])
        sparse.blendshapes = sparse.blendshapes[:, support]

        def run(pose: torch.Tensor, phenotype: torch.Tensor):
            params = BodyParams(pose=pose, phenotype=phenotype)
            batch = params.batch_size
            out = sparse(pose_parameters=self._deltas(params, batch),
                         phenotype_kwargs=self._phenotype(params, batch))
            keypoints = torch.einsum("ks,bsc->bkc", weights, self._native(out["vertices"]))
            return keypoints, self._native(out["bone_poses"][..., :3, 3])

        return run

    # -- parameters -----------------------------------------------------------------------

    def rest_params(self, batch_size: int = 1) -> BodyParams:
        zeros = torch.zeros
        kw = dict(dtype=self.dtype, device=self.device)
        return BodyParams(
            pose=zeros(batch_size, len(self.bone_names), 3, **kw),
            phenotype=torch.full((batch_size, len(self.phenotype_names)), 0.5, **kw),
            rotation=zeros(batch_size, 3, **kw),
            translation=zeros(batch_size, 3, **kw),
            scale=torch.ones(batch_size, **kw),
        )

    def pose_from_dict(
        self, bone_rotations: dict[str, object], batch_size: int = 1
    ) -> torch.Tensor:
        return pose_tensor_from_dict(
            bone_rotations, self.bone_names, batch_size, self.dtype, self.device, "anny pose"
        )

    # -- forward --------------------------------------------------------------------------

    def _deltas(self, params: BodyParams, batch_size: int) -> torch.Tensor:
        """(B, J, 4, 4) anny-native per-bone delta transforms (rotations only)."""
        joints = len(self.bone_names)
        if params.pose is None:
            rot = torch.eye(3, dtype=self.dtype, device=self.device).expand(
                batch_size, joints, 3, 3
            )
        else:
            pose = params.pose.to(device=self.device, dtype=self.dtype)
            if pose.shape[1:2] != (joints,):
                raise input_error(
                    "anny pose",
                    "shape",
                    tuple(pose.shape),
                    f"(B, {joints}, 3) axis-angle or (B, {joints}, 3, 3)",
                )
            rot = change_rotmat_frame(rotation_matrix(pose, "anny pose"), self._to_body.T)
        rot = rot.expand(batch_size, joints, 3, 3)
        kw = dict(dtype=self.dtype, device=self.device)
        top = torch.cat([rot, torch.zeros(batch_size, joints, 3, 1, **kw)], dim=-1)
        bottom = torch.tensor([0.0, 0.0, 0.0, 1.0], **kw).expand(batch_size, joints, 1, 4)
        return torch.cat([top, bottom], dim=-2)

    def _phenotype(self, params: BodyParams, batch_size: int) -> torch.Tensor:
        count = len(self.phenotype_names)
        if params.phenotype is None:
            return torch.full((batch_size, count), 0.5, dtype=self.dtype, device=self.device)
        if params.phenotype.shape != (batch_size, count):
            raise input_error(
                "anny phenotype",
                "shape",
                tuple(params.phenotype.shape),
                f"({batch_size}, {count}) values in [0, 1] for {self.phenotype_names}",
            )
        return params.phenotype.to(device=self.device, dtype=self.dtype)

    def _native(self, points: torch.Tensor) -> torch.Tensor:
        return points @ self._to_body.T

    def articulate(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        batch_size = params.batch_size
        deltas, phenotype = self._deltas(params, batch_size), self._phenotype(params, batch_size)
        vertices = proxy_vertices = keypoints = None
        out = None
        if full:
            out = self._full(pose_parameters=deltas, phenotype_kwargs=phenotype)
            vertices = self._native(out["vertices"])  # (B, V, 3)
            keypoints = self._keypoints({"vertices": vertices})  # (B, 17, 3)
        if proxy:
            proxy_out = self._proxy(pose_parameters=deltas, phenotype_kwargs=phenotype)
            proxy_vertices = self._native(proxy_out["vertices"])  # (B, Vp, 3)
            out = out if out is not None else proxy_out
        if out is None:
            raise input_error("anny articulate", "full/proxy", (full, proxy), "at least one True")
        joints = self._native(out["bone_poses"][..., :3, 3])  # (B, J, 3)
        lowest = (vertices if vertices is not None else proxy_vertices)[..., 1].amax(dim=1)
        root = joints[:, 0]
        zero = torch.zeros_like(lowest)
        sole = torch.stack([zero, lowest, zero], dim=-1)
        return PosedBody(vertices, proxy_vertices, keypoints, joints, root, sole)

    def __call__(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        posed = self.articulate(params, full=full, proxy=proxy)
        return posed.placed(params.rotation, params.translation, params.scale)

    # -- parts ----------------------------------------------------------------------------

    def _derive_parts(self) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        from anny.skinning.skinning import dense_bone_weights

        with torch.no_grad():
            rest = self.articulate(BodyParams(), full=True, proxy=True)
        bones = anny_part_bones(self.bone_names)
        joints = rest.joints[0].double().cpu().numpy()

        def joint(name: str) -> np.ndarray:
            return joints[self.bone_names.index(name)]

        hip_y, knee_y = joint("upperleg01.L")[1], joint("lowerleg01.L")[1]
        common = dict(
            root_y=float(joint("root")[1]), buttocks_lowest_y=float(hip_y + 0.45 * (knee_y - hip_y))
        )
        results = []
        for model, vertices, faces in (
            (self._full, rest.vertices, self.faces),
            (self._proxy, rest.proxy_vertices, self.proxy_faces),
        ):
            weights = (
                dense_bone_weights(
                    model.vertex_bone_weights, model.vertex_bone_indices, model.bone_count
                )
                .double()
                .cpu()
                .numpy()
            )
            points = vertices[0].double().cpu().numpy()
            palms = {}
            for side, tag in (("left", "L"), ("right", "R")):
                hand = weights[
                    :, [self.bone_names.index(b) for b in getattr(bones, f"{side}_hand")]
                ]
                palms[side] = palm_direction(
                    points[hand.sum(1) > 0.5], joint(f"finger3-1.{tag}"), joint(f"finger3-3.{tag}")
                )
            results.append(
                derive_part_vertices(
                    points,
                    faces.cpu().numpy(),
                    weights,
                    self.bone_names,
                    bones,
                    palms,
                    device=self.device,
                    **common,
                )
            )
        return results[0], results[1]
