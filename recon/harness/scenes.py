"""Which scene folders a job works on (``cfg.data``)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from recon.errors import ReconError, input_error
from recon.inputs.photo_suite import NAME as PHOTO_SUITE


def is_scene_folder(folder: Path) -> bool:
    """A benchmark scene (gt/), a recon-scene/1 folder, or a user's scene: image.png (with
    init/humans.json, which the scene's run asks for when it is missing)."""
    return ((folder / "gt" / "scene.json").is_file() or (folder / "scene.json").is_file()
            or (folder / "image.png").is_file())


def data_root(cfg: DictConfig) -> Path:
    """``data.root``, or the built-in suite (generated into the cache on first use)."""
    if cfg.data.root is None and cfg.data.get("suite") == PHOTO_SUITE:
        from recon.inputs.photo_suite import ensure_photo_suite

        return ensure_photo_suite(cfg.get("cache", {}).get("dir"))
    if cfg.data.root is None and cfg.data.detector == "coco":
        raise input_error("config", "data.root", None, "the folder of scene folders that "
                          f"recon-prepare wrote (data.detector=coco reads their detections), "
                          f"or data.suite={PHOTO_SUITE} (data=coco)")
    if cfg.data.root is None:
        from recon.data.suite import default_suite_root

        return Path(default_suite_root(cfg))
    root = Path(str(cfg.data.root)).expanduser()
    if not root.is_dir():
        raise input_error("config", "data.root", str(root), "an existing folder of scene folders")
    return root


def find_scenes(cfg: DictConfig, root: Path | None = None) -> list[Path]:
    """Scene folders under the data root, sorted by name, filtered by ``data.scenes`` and
    cut to ``data.limit``. A root that is itself a scene folder is a suite of one."""
    root = data_root(cfg) if root is None else root
    if is_scene_folder(root):
        found = [root]
    else:
        found = sorted((p for p in root.iterdir() if p.is_dir() and is_scene_folder(p)),
                       key=lambda p: p.name)
    if not found:
        raise ReconError(_no_scenes_message(root, cfg))
    if cfg.data.scenes is not None:
        wanted = [str(s) for s in cfg.data.scenes]
        names = {p.name for p in found}
        missing = [s for s in wanted if s not in names]
        if missing:
            raise input_error("config", "data.scenes", missing,
                              f"names of scene folders in {root}")
        found = [p for p in found if p.name in set(wanted)]
    if cfg.data.root is None and cfg.data.get("suite_scenes") is not None:
        found = found[: int(cfg.data.suite_scenes)]
    if cfg.data.limit is not None:
        found = found[: int(cfg.data.limit)]
    return found


def _no_scenes_message(root: Path, cfg: DictConfig) -> str:
    """Why ``root`` has no scene folders, in the words of the data it looks like."""
    images = [p for p in root.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png")]
    if images or cfg.data.detector == "coco":
        return (f"{root}: no scene folders; make one per photo with recon-prepare IMAGE --out "
                f"{root}/NAME --detections FILE (or --boxes FILE), then recon-run data=photos "
                f"data.root={root}")
    return (f"{root}: no scene folders (subfolders with gt/scene.json or scene.json); "
            "expected a folder written by recon-synth --out, or photos prepared by "
            "recon-prepare")
