"""Speed of ``recon-prepare`` on a 640 x 480 photo with 4 boxes and no regressor file: the
whole command (start-up, reading the photo, GrabCut on every box, the silhouette fit of
anny to each person, writing the folder), wall time and peak RSS of the process.

    ANNY_CACHE_DIR=~/.cache/anny python benchmarks/prepare.py --repeats 3

The photo is scikit-image's public-domain ``astronaut()`` and CC0 ``camera()`` side by side
on a 640 x 480 canvas. The boxes make the workload the target names (two people to fit,
two objects to segment): the two people, and two regions labelled as objects for timing
only (the photos hold no object of the eight categories).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
BOXES = [{"category": "person", "bbox": [8, 86, 238, 400]},
         {"category": "person", "bbox": [330, 130, 540, 400]},
         {"category": "bench", "bbox": [420, 140, 470, 180]},   # the video camera
         {"category": "laptop", "bbox": [240, 290, 320, 400]}]  # the helmet


def make_photo(folder: Path) -> Path:
    import cv2
    from PIL import Image
    from skimage import data

    canvas = np.full((480, 640, 3), 200, np.uint8)
    canvas[80:400, 0:320] = cv2.resize(data.astronaut(), (320, 320), interpolation=cv2.INTER_AREA)
    grey = cv2.resize(data.camera(), (320, 320), interpolation=cv2.INTER_AREA)
    canvas[80:400, 320:640] = np.repeat(grey[..., None], 3, axis=2)
    path = folder / "photo.jpg"
    Image.fromarray(canvas).save(path, quality=92)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="recon-prepare-bench-"))
    try:
        photo = make_photo(work)
        boxes = work / "boxes.json"
        boxes.write_text(json.dumps(BOXES))
        times, cpu = [], []
        for k in range(args.repeats):
            out = work / f"scene{k}"
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            done = subprocess.run([str(BIN / "recon-prepare"), str(photo), "--out", str(out),
                                   "--boxes", str(boxes), "-q"], capture_output=True,
                                  text=True, env=os.environ)
            times.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
            if done.returncode != 0:
                raise SystemExit(done.stderr)
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        record = json.loads((work / "scene0" / "prepare.json").read_text())
        ious = [p["silhouette_iou"] for p in record["humans"]["people"]]
        print(f"recon-prepare 640x480, 4 boxes, no regressor file ({args.repeats} runs)")
        print(f"  wall time: median {statistics.median(times):.2f} s, "
              f"min {min(times):.2f} s, max {max(times):.2f} s")
        print(f"  CPU time:  median {statistics.median(cpu):.2f} s (user + sys; about the wall "
              f"time on an idle machine; load average now {os.getloadavg()[0]:.1f})")
        print(f"  peak RSS:  {peak:.0f} MB")
        print(f"  people fitted: {len(ious)} (silhouette IoU {', '.join(f'{v:.2f}' for v in ious)})"
              f"; masks by GrabCut: {record['detections']['masks_from_grabcut']}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
