"""``recon-import``: another method's people as a ``recon-scene/1`` folder, for ``recon-eval``.

    recon-import FILE --format romp|bev|hmr2|multihmr --image IMAGE [--smpl-model FILE]
                 --out SCENE_DIR [--job JOB_DIR [--gt GT]]

The people stay where the method put them: the scene's camera is the method's own (ROMP /
BEV: 60 degrees over the long side; HMR2: 5000 / 256 max(W, H) unless the file says; Multi-HMR:
its ``K``), so the scores are those of its output as is. With ``--smpl-model`` the meshes are
the method's SMPL / SMPL-X meshes; without, anny fitted to the file's 3-D joints stands in for
them (``recon.inputs.regressors``). Each person's visible mask is its part of a render of all
the imported meshes (the front mesh per pixel). None of these formats carries objects.
The folder is written whole or not at all. With ``--job`` the scene is also added to a job
folder (``recon.inputs.import_job``) that ``recon-report`` reads beside ``recon-run``'s.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from recon.errors import ReconError, input_error
from recon.scene import Camera, Instance, Scene, mask_bbox

IMPORT_FORMATS = ("romp", "bev", "hmr2", "multihmr")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recon-import",
        description="Write another method's people (ROMP, BEV, HMR2, Multi-HMR output) as a "
                    "recon-scene/1 folder in its own camera frame, for recon-eval.")
    parser.add_argument("file", help="the method's output file")
    parser.add_argument("--format", required=True, help="one of " + ", ".join(IMPORT_FORMATS))
    parser.add_argument("--image", required=True, help="the photo the method ran on")
    parser.add_argument("--smpl-model", help="SMPL / SMPL-X model file: the method's own "
                        "meshes (without: anny fitted to its joints)")
    parser.add_argument("--out", required=True, help="scene folder to write (must not exist)")
    parser.add_argument("--job", help="also add the scene to this job folder (one per "
                        "method), for recon-report")
    parser.add_argument("--gt", help="with --job: the photo's ground-truth scene folder, to "
                        "score against")
    parser.add_argument("--device", default="cpu", help="torch device (default cpu)")
    return parser


def read_image(path: Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB, EXIF orientation applied (OpenCV's default)."""
    import cv2

    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected the photo the method ran on")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise input_error(path, "image", path.name, "a readable PNG or JPEG image")
    return np.ascontiguousarray(bgr[..., ::-1])


def method_camera(path: Path, fmt: str, width: int, height: int) -> tuple[Camera, str]:
    """The camera the method's metric output assumes, and the reader's format name."""
    from recon.inputs.regressors.people import load_mapping

    if fmt in ("romp", "bev"):
        from recon.inputs.regressors.romp import romp_camera

        return romp_camera(width, height), fmt
    if fmt == "hmr2":
        from recon.inputs.regressors.hmr2 import read_hmr2

        return read_hmr2(path, width, height).camera, fmt
    from recon.inputs.regressors.multihmr import ANNY_RIG_BONES, export_camera

    doc = load_mapping(path, "a Multi-HMR export .npz")
    rot = doc.get("rotmat", doc.get("rotvec"))
    bones = np.shape(rot)[1] if rot is not None and np.ndim(rot) >= 3 else None
    kind = "multihmr-anny" if bones == ANNY_RIG_BONES else "multihmr-smplx"
    return export_camera(path, doc, width, height), kind


def people_meshes(humans, body_name: str, camera: Camera, smpl_model, device) -> list[tuple]:
    """(vertices (V, 3) camera frame, faces (F, 3), meta) per HumanInit."""
    import roma

    from recon.bodies import BodyParams, load_body_model

    kw = {"model_path": smpl_model} if body_name == "smplx" else {}
    model = load_body_model(body_name, device=device, **kw)
    out = []
    for h in humans:
        phen = torch.tensor([[h.phenotype[n] for n in model.phenotype_names]],
                            dtype=model.dtype, device=model.device)
        pose = model.pose_from_dict({k: torch.tensor(v) for k, v in h.pose.items()})
        rot = torch.tensor([h.rotation], dtype=model.dtype, device=model.device)
        trans = torch.tensor([h.camera.translation(camera.f)], dtype=model.dtype,
                             device=model.device)
        with torch.no_grad():
            body = model(BodyParams(pose=pose, phenotype=phen, rotation=rot,
                                    translation=trans), proxy=False)
        meta = {"rotation": roma.rotvec_to_rotmat(rot[0]).cpu().tolist(),
                "translation": trans[0].cpu().tolist(), "scale": 1.0,
                "body_model": body_name, **h.extra}
        out.append((body.vertices[0].cpu().numpy().astype(np.float32),
                    model.faces.cpu().numpy(), meta))
    return out


def visible_masks(meshes: list[tuple], camera: Camera, device) -> list[np.ndarray]:
    """Each mesh's pixels where it is the front-most of all."""
    from recon.render import render_meshes, scene_visibility

    verts = [torch.as_tensor(v, device=device) for v, _, _ in meshes]
    faces = [torch.as_tensor(f, device=device) for _, f, _ in meshes]
    out = render_meshes(verts, faces, camera, with_depth=True, with_silhouette=False)
    front = scene_visibility(out).instance.cpu().numpy()
    return [front == k for k in range(len(meshes))]


def import_scene(file: Path, fmt: str, image_path: Path, out: Path,
                 smpl_model: str | None = None, device: str = "cpu") -> Path:
    """Write the scene folder ``out``; returns its scene.json."""
    from recon.inputs.regressors import read_people
    from recon.scene_io import write_scene

    if fmt not in IMPORT_FORMATS:
        raise input_error("recon-import", "--format", fmt, "one of " + ", ".join(IMPORT_FORMATS))
    if out.exists():
        raise ReconError(f"{out}: already exists; expected a new scene folder")
    image = read_image(image_path)
    height, width = image.shape[:2]
    if not file.is_file():
        raise ReconError(f"{file}: file not found; expected the {fmt} output file")
    camera, kind = method_camera(file, fmt, width, height)
    humans, body_name = read_people(file, kind, camera, smpl_model=smpl_model, device=device)
    meshes = people_meshes(humans, body_name, camera, smpl_model, device)
    masks = visible_masks(meshes, camera, device)
    instances = [Instance(h.id, "human", "person", v, f, mask=m,
                          bbox=mask_bbox(m) if m.any() else h.bbox, score=h.score, meta=meta)
                 for h, (v, f, meta), m in zip(humans, meshes, masks, strict=True)]
    scene = Scene(camera, instances, image=image,
                  meta={"stage": "result", "method": fmt, "imported_from": str(file),
                        "body_model": body_name, "initial": False})
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        write_scene(scene, staging)
        staging.rename(out)
    finally:
        if staging.exists():
            shutil.rmtree(staging)
    return out / "scene.json"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.gt and not args.job:
            raise ReconError("option --gt is given without --job; expected both (the ground "
                             "truth scores the scene in the job folder)")
        path = import_scene(Path(args.file), args.format, Path(args.image), Path(args.out),
                            smpl_model=args.smpl_model, device=args.device)
        if args.job:
            from recon.inputs.import_job import add_to_job

            out = Path(args.out)
            add_to_job(Path(args.job), out.name, out, args.format,
                       Path(args.gt) if args.gt else None)
            print(f"recon-import: added {out.name} to {args.job}")
    except ReconError as err:
        print(f"recon-import: {err}", file=sys.stderr)
        return 2
    print(f"recon-import: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
