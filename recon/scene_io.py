"""Reading and writing scenes in the `recon-scene/1` exchange format, with validation.

Every problem with a scene folder raises :class:`recon.errors.ReconError` naming the file,
the field, the value found and what was expected.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.scene import FORMAT, Camera, Instance, Scene, decode_mask, encode_mask, mask_bbox

SCENE_FILE = "scene.json"


def write_scene(scene: Scene, folder: str | Path, image_name: str = "image.png") -> Path:
    """Write ``scene`` to ``folder`` (created); returns the path of its scene.json."""
    import cv2
    import trimesh

    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    cam = scene.camera
    image_entry: dict[str, Any] = {"width": cam.width, "height": cam.height}
    if scene.image is not None:
        cv2.imwrite(str(folder / image_name), np.ascontiguousarray(scene.image[..., ::-1]))
        image_entry["path"] = image_name
    entries = []
    for inst in scene.instances:
        mesh_rel = f"meshes/{inst.id}.ply"
        mesh = trimesh.Trimesh(np.asarray(inst.vertices, dtype=np.float32),
                               np.asarray(inst.faces, dtype=np.int64), process=False)
        (folder / mesh_rel).write_bytes(mesh.export(file_type="ply", encoding="binary"))
        entry: dict[str, Any] = {"id": inst.id, "kind": inst.kind, "category": inst.category,
                                 "mesh": mesh_rel}
        bbox = inst.bbox if inst.bbox is not None else (
            mask_bbox(inst.mask) if inst.mask is not None else None)
        if bbox is not None:
            entry["bbox"] = [float(v) for v in bbox]
        if inst.mask is not None:
            entry["mask"] = encode_mask(inst.mask)
        if inst.score is not None:
            entry["score"] = float(inst.score)
        if inst.meta:
            entry["meta"] = inst.meta
        entries.append(entry)
    doc = {"format": FORMAT, "image": image_entry,
           "camera": {"f": cam.f, "cx": cam.cx, "cy": cam.cy},
           "instances": entries, "meta": scene.meta}
    path = folder / SCENE_FILE
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
    return path


def read_scene(folder: str | Path, load_image: bool = True) -> Scene:
    """Read and validate a scene folder (or the path of its scene.json)."""
    folder = Path(folder)
    if folder.name == SCENE_FILE:
        folder = folder.parent
    path = folder / SCENE_FILE
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a {FORMAT} scene folder")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(doc, dict):
        raise input_error(path, "<root>", type(doc).__name__, "a JSON object")
    if doc.get("format") != FORMAT:
        raise input_error(path, "format", doc.get("format"), f"'{FORMAT}'")
    camera = _read_camera(path, doc)
    image = _read_image(path, folder, doc, camera) if load_image else None
    raw = doc.get("instances")
    if not isinstance(raw, list):
        raise input_error(path, "instances", raw, "a list of instances")
    instances, seen = [], set()
    for k, entry in enumerate(raw):
        inst = _read_instance(path, folder, k, entry, camera)
        if inst.id in seen:
            raise input_error(path, f"instances[{k}].id", inst.id, "ids unique within the scene")
        seen.add(inst.id)
        instances.append(inst)
    meta = doc.get("meta") or {}
    return Scene(camera=camera, instances=instances, image=image, meta=meta)


def _number(path: Path, field: str, value: Any, positive: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        raise input_error(path, field, value, "a positive finite number" if positive
                          else "a finite number")
    return float(value)


def _read_camera(path: Path, doc: dict) -> Camera:
    img, cam = doc.get("image"), doc.get("camera")
    if not isinstance(img, dict):
        raise input_error(path, "image", img, "an object with width and height")
    if not isinstance(cam, dict):
        raise input_error(path, "camera", cam, "an object with f, cx, cy")
    w = _number(path, "image.width", img.get("width"), positive=True)
    h = _number(path, "image.height", img.get("height"), positive=True)
    if w != int(w) or h != int(h):
        raise input_error(path, "image.width/height", (w, h), "whole numbers of pixels")
    return Camera(f=_number(path, "camera.f", cam.get("f"), positive=True),
                  cx=_number(path, "camera.cx", cam.get("cx")),
                  cy=_number(path, "camera.cy", cam.get("cy")), width=int(w), height=int(h))


def _read_image(path: Path, folder: Path, doc: dict, camera: Camera) -> np.ndarray | None:
    import cv2

    rel = doc["image"].get("path")
    if rel is None:
        return None
    file = folder / rel
    if not file.is_file():
        raise input_error(path, "image.path", rel, f"an existing image file ({file} is missing)")
    bgr = cv2.imread(str(file), cv2.IMREAD_COLOR)
    if bgr is None:
        raise input_error(path, "image.path", rel, "a readable PNG/JPEG image")
    if bgr.shape[:2] != (camera.height, camera.width):
        raise input_error(path, "image.path", f"{rel} of size {bgr.shape[1]}x{bgr.shape[0]}",
                          f"an image of {camera.width}x{camera.height} as image.width/height say")
    return np.ascontiguousarray(bgr[..., ::-1])


def _read_instance(path: Path, folder: Path, k: int, entry: Any, camera: Camera) -> Instance:
    import trimesh

    where = f"instances[{k}]"
    if not isinstance(entry, dict):
        raise input_error(path, where, entry, "an object")
    for key in ("id", "kind", "category", "mesh"):
        if not isinstance(entry.get(key), str) or not entry.get(key):
            raise input_error(path, f"{where}.{key}", entry.get(key), "a non-empty string")
    if entry["kind"] not in ("human", "object"):
        raise input_error(path, f"{where}.kind", entry["kind"], "'human' or 'object'")
    mesh_file = folder / entry["mesh"]
    if not mesh_file.is_file():
        raise input_error(path, f"{where}.mesh", entry["mesh"], f"an existing PLY file "
                          f"({mesh_file} is missing)")
    try:
        mesh = trimesh.load(mesh_file, file_type="ply", process=False, force="mesh")
        vertices = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except Exception as err:  # noqa: BLE001 - any parse failure is a bad file
        raise input_error(path, f"{where}.mesh", entry["mesh"], f"a readable PLY mesh ({err})"
                          ) from None
    if len(vertices) == 0 or len(faces) == 0:
        raise input_error(path, f"{where}.mesh", entry["mesh"],
                          f"a non-empty mesh (found {len(vertices)} vertices, {len(faces)} faces)")
    if not np.isfinite(vertices).all():
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise input_error(path, f"{where}.mesh", entry["mesh"],
                          f"finite vertex coordinates ({bad} vertices are NaN or infinite)")
    mask = None
    if entry.get("mask") is not None:
        mask = _read_mask(path, f"{where}.mask", entry["mask"], camera)
    bbox = None
    if entry.get("bbox") is not None:
        bbox = _read_bbox(path, f"{where}.bbox", entry["bbox"], camera)
    elif mask is not None:
        bbox = mask_bbox(mask)
    score = entry.get("score")
    if score is not None:
        score = _number(path, f"{where}.score", score)
    return Instance(id=entry["id"], kind=entry["kind"], category=entry["category"],
                    vertices=vertices, faces=faces, mask=mask, bbox=bbox, score=score,
                    meta=entry.get("meta") or {})


def _read_mask(path: Path, field: str, rle: Any, camera: Camera) -> np.ndarray:
    if not isinstance(rle, dict) or "size" not in rle or "counts" not in rle:
        raise input_error(path, field, rle, "a COCO RLE object with 'size' and 'counts'")
    size = rle["size"]
    if list(size) != [camera.height, camera.width]:
        raise input_error(path, f"{field}.size", size,
                          f"[{camera.height}, {camera.width}] (the image height and width)")
    try:
        return decode_mask(rle)
    except Exception as err:  # noqa: BLE001 - pycocotools raises plain exceptions
        raise input_error(path, f"{field}.counts", rle["counts"], f"valid RLE counts ({err})"
                          ) from None


def _read_bbox(path: Path, field: str, bbox: Any, camera: Camera) -> tuple[float, ...]:
    if not isinstance(bbox, list) or len(bbox) != 4:
        raise input_error(path, field, bbox, "[x0, y0, x1, y1]")
    x0, y0, x1, y1 = (_number(path, field, v) for v in bbox)
    tol = 1.0
    inside = -tol <= x0 < x1 <= camera.width + tol and -tol <= y0 < y1 <= camera.height + tol
    if not inside:
        raise input_error(path, field, bbox, f"x0 < x1 and y0 < y1 inside the "
                          f"{camera.width}x{camera.height} image")
    return x0, y0, x1, y1
