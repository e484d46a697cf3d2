"""``recon-prepare IMAGE --out SCENE_DIR``: a photo and what detectors and regressors said
about it, as a scene folder that ``recon-run data=photos data.root=PARENT`` reconstructs.

Writes ``image.png`` (EXIF orientation applied), ``camera.json`` (recon-camera/1),
``detections.json`` (COCO results, 91-ids and ``category_name``, RLE masks),
``init/humans.json`` (recon-humans/1) and ``prepare.json`` (what came from where). Every
detection read stays in detections.json; the method ignores those of other classes than
its eight and people, and those scoring below the minimum (logged, counted in
prepare.json). A detection the method uses but that has no mask (a box-only detector, the
``--boxes`` file, a box no SAM mask matched) is segmented from its box by GrabCut
(`recon.perception.box_prompted`). Everything is written into a temporary folder beside
SCENE_DIR and renamed at the end: a failure leaves SCENE_DIR as it was.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from recon.config import DEFAULT_MIN_SCORE
from recon.errors import ReconError, input_error
from recon.inputs.boxes import read_boxes
from recon.inputs.detections import UNLABELLED_FORMATS, RawDetection, read_detections
from recon.inputs.photo import Photo, load_photo
from recon.inputs.prepare_record import FORMAT

log = logging.getLogger("recon.prepare")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="recon-prepare", description=__doc__.split("\n\n")[0])
    p.add_argument("image", type=Path, help="the photo (JPEG or PNG)")
    p.add_argument("--out", type=Path, required=True, help="the scene folder to write")
    p.add_argument("--detections", type=Path, help="a detector's or segmenter's output")
    p.add_argument("--detections-format", help="coco|yolo-txt|yolo-json|sam-json|sam-dir|"
                   "masks (default: read from the file)")
    p.add_argument("--coco-ids", help="90 (COCO category ids 1-90) or 80 (class indices "
                   "0-79): the class ids of a coco file that names no classes (required "
                   "there) or of yolo-txt (default 80); not with --labels")
    p.add_argument("--labels", type=Path, help="class names of unlabelled masks (in mask "
                   "order, or {mask id: name}), or of yolo-txt class indices (a list in index "
                   "order, {index: name} with gaps allowed, or one name a line; null: no "
                   "class, dropped and counted; an index the file does not name is an error)")
    p.add_argument("--boxes", type=Path, help='JSON [{"category", "bbox": [x0, y0, x1, y1]}]:'
                   " segmented by GrabCut, or labelling SAM masks by box IoU")
    p.add_argument("--humans", type=Path, help="a regressor's output for the people")
    p.add_argument("--humans-format", help="romp|bev|hmr2|frankmocap|eft|multihmr-anny|"
                   "multihmr-smplx|recon")
    p.add_argument("--smpl-model", type=Path, help="your SMPL / SMPL-X model file")
    p.add_argument("--person-init", choices=("blazepose", "silhouette"), default="blazepose",
                   help="without --humans: anny fitted to BlazePose landmarks (default; the "
                   "silhouette fit where they are implausible) or to the mask alone")
    p.add_argument("--focal", type=float, help="focal length in pixels (overrides EXIF)")
    p.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE,
                   help=f"detections scoring lower are ignored (default {DEFAULT_MIN_SCORE})")
    p.add_argument("-q", "--quiet", action="store_true", help="log warnings only")
    return p.parse_args(argv)


def _check_options(args: argparse.Namespace) -> None:
    if not math.isfinite(args.min_score) or not 0.0 <= args.min_score <= 1.0:
        raise input_error("--min-score", "min-score", args.min_score, "a number in [0, 1]")
    if args.detections is None and args.boxes is None:
        raise ReconError("recon-prepare: give --detections FILE (a detector's output) or "
                         "--boxes FILE (boxes to segment); the photo alone names no instance")
    if args.detections is None and args.labels is not None:
        raise ReconError("--labels names the classes of a --detections file; give one")
    if args.smpl_model is not None and args.humans is None:
        raise ReconError("--smpl-model reads a regressor's SMPL output: give --humans FILE")
    if args.humans_format is not None and args.humans is None:
        raise ReconError("--humans-format needs --humans FILE")


def _gather(args: argparse.Namespace, photo: Photo) -> tuple[list[RawDetection], list,
                                                             dict[str, Any]]:
    """The detections read and the boxes still to segment, with what was read."""
    from recon.inputs.detections_sam import label_masks

    shape = photo.image.shape[:2]
    boxes = read_boxes(args.boxes, shape) if args.boxes is not None else None
    if args.detections is None:
        return [], list(boxes or []), {"file": None, "format": "boxes",
                                       "boxes": str(args.boxes.resolve())}
    found, info = read_detections(args.detections, args.detections_format, shape,
                                  coco_ids=args.coco_ids, image_name=args.image.name,
                                  labels=args.labels)
    if info["format"] in UNLABELLED_FORMATS:
        found, rest, how = label_masks(found, args.labels, boxes)
        info.update(how)
        if not found and not rest:
            raise ReconError(f"{args.detections}: no mask kept after labelling; expected at "
                             "least one labelled person or object")
        return found, rest, info
    if boxes is not None:
        raise ReconError(f"--boxes labels class-agnostic masks or stands alone; the "
                         f"{info['format']} file is labelled already")
    if args.labels is not None and info["format"] != "yolo-txt":
        raise ReconError(f"--labels names yolo-txt classes or class-agnostic masks; the "
                         f"{info['format']} file names its classes")
    return found, [], info


def _segment(photo: Photo, found: list[RawDetection], boxes: list, min_score: float
             ) -> tuple[list[RawDetection], dict[str, Any]]:
    """Every detection, masks added by GrabCut to the used ones that lack one."""
    from recon.perception.box_prompted import BoxPrompt, BoxPromptedSegmenter

    found = found + [RawDetection(b.name, b.score, b.bbox, None, f"boxes[{k}]")
                     for k, b in enumerate(boxes)]
    used = [k for k, d in enumerate(found) if d.category is not None and d.score >= min_score]
    todo = [k for k in used if found[k].mask is None or not found[k].mask.any()]
    h, w = photo.image.shape[:2]
    for k in todo:
        x0, y0, x1, y1 = found[k].bbox
        if min(x1, w) - max(x0, 0) < 1 or min(y1, h) - max(y0, 0) < 1:
            raise input_error(found[k].source, "bbox", list(found[k].bbox),
                              f"a box overlapping the {w}x{h} photo")
    if todo:
        prompts = [BoxPrompt(found[k].category, found[k].bbox, None, found[k].score)
                   for k in todo]
        made = BoxPromptedSegmenter(prompts).detect(photo.image)
        for k, det in zip(todo, made, strict=True):
            found[k] = RawDetection(found[k].name, found[k].score, found[k].bbox, det.mask,
                                    found[k].source + " (mask: grabcut)")
    below = sum(d.score < min_score for d in found)
    outside = Counter(d.name for d in found if d.category is None and d.score >= min_score)
    summary = {"count": len(found), "used": len(used), "min_score": min_score,
               "ignored_below_min_score": below, "ignored_outside_categories": dict(outside),
               "masks_from_grabcut": len(todo)}
    log.info("detections: %d read, %d used; ignored: %d below min score %.2f, %d of other "
             "classes (%s); %d masks by GrabCut from boxes", len(found), len(used), below,
             min_score, sum(outside.values()),
             ", ".join(f"{n} x{c}" for n, c in sorted(outside.items())) or "none", len(todo))
    if not used:
        raise ReconError(f"nothing to reconstruct: none of the {len(found)} detections is a "
                         f"person or one of the 8 object categories scoring >= {min_score}")
    return found, summary


def _coco_entries(found: list[RawDetection], image_id: str) -> list[dict[str, Any]]:
    from recon.scene import encode_mask

    entries = []
    for d in found:
        x0, y0, x1, y1 = d.bbox
        entry: dict[str, Any] = {"image_id": image_id, "category_id": d.coco_id,
                                 "category_name": d.name,
                                 "bbox": [round(v, 3) for v in (x0, y0, x1 - x0, y1 - y0)],
                                 "score": round(float(d.score), 5), "source": d.source}
        if d.mask is not None:
            entry["segmentation"] = encode_mask(d.mask)
        entries.append(entry)
    return entries


def _people(args, photo: Photo, found: list[RawDetection], min_score: float):
    """The people, their body model and what was done. With ``--person-init blazepose`` the
    masks GrabCut made from person boxes are replaced in ``found`` by BlazePose's where it
    initialised the person."""
    from recon.inputs.prepare_people import blazepose_people, read_people_file, silhouette_people

    if args.humans is not None:
        return read_people_file(args.humans, args.humans_format, photo.camera, args.smpl_model)
    used = [k for k, d in enumerate(found) if d.category == "person" and d.score >= min_score]
    persons = [(found[k].mask, found[k].bbox, found[k].score) for k in used]
    if args.person_init == "silhouette":
        return silhouette_people(persons, photo.camera)
    grabcut = " (mask: grabcut)"
    humans, body, record, masks = blazepose_people(
        photo.image, persons, [found[k].source.endswith(grabcut) for k in used], photo.camera)
    for k, mask in zip(used, masks, strict=True):
        if mask is not None:
            d = found[k]
            found[k] = RawDetection(d.name, d.score, d.bbox, mask,
                                    d.source.removesuffix(grabcut) + " (mask: blazepose)")
    return humans, body, record


def _write(tmp: Path, photo: Photo, found, humans, body: str, record: dict) -> None:
    import cv2

    from recon.inputs.camera_json import write_camera
    from recon.inputs.humans_json import write_humans

    tmp.mkdir(parents=True)
    if not cv2.imwrite(str(tmp / "image.png"), photo.image[..., ::-1]):
        raise ReconError(f"{tmp / 'image.png'}: cannot write the image")
    write_camera(tmp / "camera.json", photo.camera, photo.focal_source)
    (tmp / "detections.json").write_text(json.dumps(_coco_entries(found, record["scene"])))
    h, w = photo.image.shape[:2]
    write_humans(tmp / "init" / "humans.json", humans, w, h, body_model=body)
    (tmp / "prepare.json").write_text(json.dumps(record, indent=1) + "\n")


def _install(tmp: Path, out: Path) -> None:
    """Rename ``tmp`` to ``out``; an earlier recon-prepare folder there is replaced."""
    if out.exists():
        if not (out / "prepare.json").is_file():
            raise ReconError(f"{out}: exists and was not written by recon-prepare; choose "
                             "another --out or remove it")
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old)
    else:
        tmp.rename(out)


def prepare(args: argparse.Namespace) -> Path:
    """Write the scene folder ``args.out`` (see the module docstring)."""
    _check_options(args)
    out = args.out.expanduser().resolve()
    if out.exists() and not (out / "prepare.json").is_file():
        raise ReconError(f"{out}: exists and was not written by recon-prepare; choose "
                         "another --out or remove it")
    photo = load_photo(args.image, args.focal)
    found, boxes, read = _gather(args, photo)
    found, summary = _segment(photo, found, boxes, args.min_score)
    humans, body, people = _people(args, photo, found, args.min_score)
    record = {"format": FORMAT, "scene": out.name, "image": photo.details,
              "camera": {"f": photo.camera.f, "cx": photo.camera.cx, "cy": photo.camera.cy,
                         "source": photo.focal_source},
              "min_score": args.min_score, "detections": {**read, **summary},
              "humans": people}
    if body != "anny":
        log.warning("people use body model %s: run recon-run with body=%s", body, body)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    try:
        _write(tmp, photo, found, humans, body, record)
        _install(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    log.info("wrote %s: %d detections, %d people (%s); run: recon-run data=photos "
             "data.root=%s", out, len(found), len(humans), people["source"], out.parent)
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO,
                        format="%(levelname)s %(message)s", stream=sys.stderr)
    try:
        import torch

        torch.set_num_threads(1)
        prepare(args)
    except ReconError as err:
        print(f"recon-prepare: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
