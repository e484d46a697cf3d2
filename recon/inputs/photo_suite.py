"""``coco-persons``: the built-in suite of real photos, prepared on first use.

24 COCO-2017 photos of several people with objects of the eight categories, with COCO's own
instance polygons (``recon/inputs/coco_persons/``, its README says where they come from). On
first use each photo goes through ``recon-prepare`` exactly as a user's would — COCO's
polygons read as YOLO-seg text with COCO's 1-90 ids (``--coco-ids 90``), people initialised
by the default person initialiser — into ``<cache.dir>/suites/coco-persons/<photo id>/``.
A marker written last holds a hash of the photos and of the sources that prepare them: a
half-prepared suite, or one prepared by other sources, is prepared again. No 3D ground truth
exists for these photos: they are scored by the E-metrics, pictures and forced-choice studies.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import shutil
from pathlib import Path

from recon.errors import ReconError

NAME = "coco-persons"
PHOTOS = Path(__file__).parent / "coco_persons"
_DONE = ".complete"

log = logging.getLogger(__name__)


def photo_ids(photos: Path = PHOTOS) -> list[str]:
    """The suite's photos (COCO image ids, zero-padded as COCO names its files)."""
    ids = sorted(p.stem for p in photos.glob("*.jpg"))
    missing = [i for i in ids if not (photos / f"{i}.txt").is_file()]
    if not ids or missing:
        raise ReconError(f"{photos}: the coco-persons photos or their polygons are missing "
                         f"({missing[:3] or 'no .jpg'}); reinstall the package")
    return ids


def preparer_version(photos: Path = PHOTOS) -> str:
    """A hash of the photos, their polygons and the sources that turn them into scenes."""
    import recon

    base = Path(recon.__file__).parent
    files = sorted([*photos.glob("*.jpg"), *photos.glob("*.txt"),
                    *base.glob("inputs/*.py"), *base.glob("inputs/regressors/*.py"),
                    *base.glob("bodies/*.py"), base / "perception" / "box_prompted.py",
                    base / "categories.py", base / "scene.py"])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def suite_root(cache_dir: str | Path | None = None) -> Path:
    from recon.data.suite import default_cache_dir

    return Path(cache_dir or default_cache_dir()) / "suites" / NAME


def _is_current(root: Path, photos: Path) -> bool:
    done = root / _DONE
    return done.is_file() and done.read_text().strip() == preparer_version(photos)


def prepare_photo(photo_id: str, out: Path, photos: Path = PHOTOS) -> Path:
    """One photo as a scene folder, through recon-prepare's own arguments."""
    from recon.inputs.prepare import parse_args, prepare

    args = parse_args([str(photos / f"{photo_id}.jpg"), "--out", str(out),
                       "--detections", str(photos / f"{photo_id}.txt"),
                       "--detections-format", "yolo-txt", "--coco-ids", "90"])
    return prepare(args)


def ensure_photo_suite(cache_dir: str | Path | None = None, photos: Path = PHOTOS) -> Path:
    """The folder of the prepared suite, preparing it first if needed (process-safe).
    ``photos``: the folder of ``<id>.jpg`` and ``<id>.txt`` (the shipped 24 by default)."""
    root = suite_root(cache_dir)
    if _is_current(root, photos):
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / f".{NAME}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _is_current(root, photos):
            if root.exists():
                shutil.rmtree(root)
            ids = photo_ids(photos)
            log.info("preparing the built-in photo suite %s (%d photos) into %s (first use "
                     "only)", NAME, len(ids), root)
            from recon.harness.progress import progress

            for photo_id in progress(ids, desc=f"prepare {NAME}"):
                prepare_photo(photo_id, root / photo_id, photos)
            (root / _DONE).write_text(preparer_version(photos) + "\n")
    return root
