"""The people of a prepared scene: a regressor's file (``--humans``) or, without one, an
initialiser on the person detections: BlazePose (``--person-init blazepose``, the default;
each implausible result falls back to the silhouette) or the silhouette fit alone."""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.humans_json import FORMAT as HUMANS_FORMAT
from recon.inputs.humans_json import HumanInit, read_humans
from recon.scene import Camera, mask_bbox

log = logging.getLogger("recon.prepare")
HUMANS_FORMATS = ("romp", "bev", "hmr2", "frankmocap", "eft", "multihmr-anny", "multihmr-smplx",
                  "recon")


def _infer_format(path: Path) -> str:
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        doc = None
    if isinstance(doc, dict) and doc.get("format") == HUMANS_FORMAT:
        return "recon"
    raise input_error(path, "(format)", path.suffix or path.name,
                      "a recon-humans/1 file, or name the regressor with --humans-format "
                      + "|".join(HUMANS_FORMATS))


def _read_recon(path: Path, camera: Camera) -> tuple[list[HumanInit], str]:
    humans, header = read_humans(path)
    size = header.get("image") or {}
    if (size.get("width"), size.get("height")) != (camera.width, camera.height):
        raise input_error(path, "image", size, f"width {camera.width} and height "
                          f"{camera.height} (the photo, EXIF orientation applied)")
    return humans, str(header.get("body_model") or "anny")


def _read_regressor(path: Path, fmt: str, camera: Camera, smpl_model: Path | None
                    ) -> tuple[list[HumanInit], str]:
    try:
        from recon.inputs.regressors import read_people
    except ModuleNotFoundError as err:
        if err.name not in ("recon.inputs.regressors",):
            raise
        raise ReconError(f"--humans-format {fmt}: this installation has no reader of "
                         "regressor files (recon.inputs.regressors); convert the file to "
                         "recon-humans/1 and pass --humans-format recon") from None
    return read_people(path, fmt, camera, smpl_model=smpl_model, device="cpu")


def read_people_file(path: Path, fmt: str | None, camera: Camera, smpl_model: Path | None
                     ) -> tuple[list[HumanInit], str, dict[str, Any]]:
    """The humans of a regressor's file, its body model name and what was read."""
    if not path.exists():
        raise ReconError(f"{path}: file not found; expected the regressor's output (--humans)")
    if fmt is None:
        fmt = _infer_format(path)
    elif fmt not in HUMANS_FORMATS:
        raise input_error("--humans-format", "format", fmt, "one of " + ", ".join(HUMANS_FORMATS))
    if smpl_model is not None and fmt in ("recon", "multihmr-anny"):
        raise input_error("--smpl-model", "smpl-model", str(smpl_model),
                          f"no SMPL model with --humans-format {fmt} (it is not SMPL output)")
    if fmt == "recon":
        humans, body = _read_recon(path, camera)
    else:
        humans, body = _read_regressor(path, fmt, camera, smpl_model)
    if not humans:
        raise ReconError(f"{path}: no people in the {fmt} file; expected at least one (leave "
                         "out --humans to initialise people from their masks)")
    log.info("people: %d from %s (%s, body model %s)", len(humans), path.name, fmt, body)
    return humans, body, {"source": fmt, "file": str(path.resolve()), "body_model": body,
                          "count": len(humans)}


def _silhouette_record(human: HumanInit) -> dict[str, Any]:
    """What prepare.json says of a silhouette-fitted person (and the log, of one cut by the
    photo's edge)."""
    record = {key: human.extra[key] for key in ("preset", "silhouette_iou")}
    cut = human.extra.get("cut_by") or []
    if cut:
        record["cut_by"] = cut
        # The fit tries larger bodies only for a cut at the top or the bottom, not both.
        larger = ("top" in cut) != ("bottom" in cut)
        log.info("people: %s runs on out of the photo (%s edge)%s", human.id, "/".join(cut),
                 ": larger bodies running on beyond the picture were tried in its silhouette "
                 "fit too" if larger else "")
    return record


def silhouette_people(people: list[tuple[np.ndarray, tuple, float]], camera: Camera
                      ) -> tuple[list[HumanInit], str, dict[str, Any]]:
    """anny fitted to each (mask, box, score) of a person detection."""
    from recon.inputs.silhouette_init import WEAKEST_NOTE, fit_silhouette

    humans: list[HumanInit] = []
    if people:
        from recon.bodies import load_body_model

        model = load_body_model("anny", device="cpu")
        for k, (mask, box, score) in enumerate(people):
            # fitted in the mask's own box; the detection's box stays (it matches the person
            # to the detection in the run)
            fit = fit_silhouette(model, mask, mask_bbox(mask), camera, f"h{k}", score)
            humans.append(replace(fit, bbox=tuple(float(v) for v in box)))
    if humans:
        log.warning("people: %d initialised by silhouette fitting (%s)", len(humans),
                    WEAKEST_NOTE)
    per_person = [{"id": h.id, **_silhouette_record(h)} for h in humans]
    return humans, "anny", {"source": "silhouette", "quality": "weakest", "note": WEAKEST_NOTE,
                            "body_model": "anny", "count": len(humans), "people": per_person}


def blazepose_people(image: np.ndarray, people: list[tuple[np.ndarray, tuple, float]],
                     from_box: list[bool], camera: Camera
                     ) -> tuple[list[HumanInit], str, dict[str, Any], list[np.ndarray | None]]:
    """anny fitted to BlazePose's landmarks of each (mask, box, score) person detection
    (``recon.inputs.blazepose_init``; a larger square where the first finds no person, the
    landmarks on the person's own mask or box), then placed again against the detection's
    mask (``recon.inputs.blazepose_refine``, kept where it overlaps the mask better); the
    silhouette fit where the landmarks are implausible. Where a person's mask was made from
    the box (``from_box``: GrabCut) and BlazePose initialised them, its person mask inside
    the box replaces GrabCut's (a pixel two such people claim goes to the smaller box) and
    is the one refined against; returns those masks, None for the others."""
    from recon.inputs.blazepose import MEDIAPIPE_VERSION, BlazePose
    from recon.inputs.blazepose_init import (
        BlazePoseSettings,
        fit_people,
        person_mask,
        person_region,
    )
    from recon.inputs.blazepose_refine import refine_to_mask
    from recon.inputs.silhouette_init import WEAKEST_NOTE, fit_silhouette

    if not people:
        return [], "anny", {"source": "blazepose", "body_model": "anny", "count": 0,
                            "counts": {"blazepose": 0, "silhouette": 0}, "people": []}, []
    from recon.bodies import load_body_model

    model = load_body_model("anny", device="cpu")
    settings = BlazePoseSettings()
    boxes = [tuple(float(v) for v in box) for _, box, _ in people]
    with BlazePose() as pose:
        marks, scales = pose.detect_with_retries(image, boxes)
    ids = [f"h{k}" for k in range(len(people))]
    regions = [person_region(boxes[k], image.shape[:2], None if from_box[k] else mask, settings)
               for k, (mask, _, _) in enumerate(people)]
    fits = fit_people(model, marks, boxes, camera, ids, [s for _, _, s in people], settings,
                      regions)
    masks: list[np.ndarray | None] = [None] * len(people)
    boxed = [k for k in range(len(people)) if from_box[k]]
    refine = {k for k in boxed if fits[k].human is not None and marks[k].mask is not None
              and person_mask(marks[k], boxes[k]).any()}
    if refine:
        from recon.perception.box_prompted import resolve_overlaps

        mine = [person_mask(marks[k], boxes[k]) if k in refine else people[k][0]
                for k in boxed]
        resolved = resolve_overlaps(mine, [boxes[k] for k in boxed])
        for k, mask in zip(boxed, resolved, strict=True):
            if k in refine:
                masks[k] = mask
    humans, per_person, refits = [], [], 0
    for k, (fit, (mask, box, score)) in enumerate(zip(fits, people, strict=True)):
        if fit.human is not None:
            target = masks[k] if from_box[k] else mask
            human = fit.human
            if target is not None and target.any():
                refined = refine_to_mask(model, human, target, camera)
                human, refits = refined.human, refits + refined.kept
            humans.append(human)
            per_person.append({"id": ids[k], "source": "blazepose", "roi_scale": scales[k],
                               **{key: human.extra[key] for key in (
                                   "fit_rmse_m", "fit_rmse_px", "visible_landmarks",
                                   "standing_height_m")},
                               "mask": "blazepose" if masks[k] is not None else "detection",
                               "mask_refit": human.extra.get("mask_refit")})
            continue
        log.warning("people: %s %s: BlazePose unusable (%s); silhouette fit instead", ids[k],
                    [round(v) for v in box], fit.reason)
        sil = fit_silhouette(model, mask, mask_bbox(mask), camera, ids[k], score)
        humans.append(replace(sil, bbox=box))
        per_person.append({"id": ids[k], "source": "silhouette", "fallback": fit.reason,
                           **_silhouette_record(sil)})
    counts = Counter(p["source"] for p in per_person)
    log.info("people: %d of %d initialised by BlazePose landmarks (%d placed again against "
             "their masks), %d by silhouette fitting; %d masks from BlazePose",
             counts["blazepose"], len(people), refits, counts["silhouette"], len(refine))
    record: dict[str, Any] = {
        "source": "blazepose" if counts["blazepose"] else "silhouette",
        "model": f"BlazePose GHUM full (mediapipe {MEDIAPIPE_VERSION})",
        "body_model": "anny", "count": len(humans),
        "counts": {"blazepose": counts["blazepose"], "silhouette": counts["silhouette"]},
        "masks_from_blazepose": len(refine), "mask_refits": refits, "people": per_person}
    if counts["silhouette"]:
        log.warning("people: %d initialised by silhouette fitting (%s)", counts["silhouette"],
                    WEAKEST_NOTE)
        record.update(quality="weakest" if not counts["blazepose"] else "mixed",
                      note=WEAKEST_NOTE)
    return humans, "anny", record, masks
