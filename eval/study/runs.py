"""Run and sweep folders as a study sees them.

A run folder holds ``RUN/scenes/<scene>/result/`` (each a ``recon-scene/1`` folder whose
``image.png`` is the input image) and optionally ``RUN/status.json``, a JSON object that may
carry ``"method"``, ``"ablation"`` and ``"status"``. A sweep folder holds job folders
``SWEEP/<n>/``, each a run folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from recon.errors import ReconError, input_error

SCENES_DIR = "scenes"
RESULT_DIR = "result"
STATUS_FILE = "status.json"


@dataclass(frozen=True)
class Run:
    """One run folder: where it is, what to call it and which scenes it reconstructed."""

    path: Path
    label: str
    method: str
    ablation: str | None
    ok: bool  # False when status.json says the job failed
    scenes: tuple[str, ...]

    def scene_folder(self, scene: str) -> Path:
        return self.path / SCENES_DIR / scene / RESULT_DIR


def read_run(path: str | Path) -> Run:
    """Read a run folder; raises :class:`ReconError` when it is missing or malformed."""
    path = Path(path)
    if not path.is_dir():
        raise ReconError(f"{path}: run folder not found")
    status = _read_status(path)
    method = status.get("method") or path.resolve().name
    ablation = status.get("ablation")
    for key, value in (("method", method), ("ablation", ablation)):
        if value is not None and not isinstance(value, str):
            raise input_error(path / STATUS_FILE, key, value, "a string")
    label = f"{method}/{ablation}" if ablation else method
    ok = status.get("status", "ok") == "ok"
    scenes_dir = path / SCENES_DIR
    found = scenes_dir.iterdir() if scenes_dir.is_dir() else ()
    scenes = tuple(sorted(p.name for p in found if (p / RESULT_DIR / "scene.json").is_file()))
    return Run(path, label, method, ablation, ok, scenes)


def _read_status(path: Path) -> dict:
    file = path / STATUS_FILE
    if not file.is_file():
        return {}
    try:
        doc = json.loads(file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ReconError(f"{file}: not valid JSON ({err})") from None
    if not isinstance(doc, dict):
        raise input_error(file, "<root>", type(doc).__name__, "a JSON object")
    return doc


def sweep_pairs(sweep: str | Path, reference_ablation: str) -> tuple[Run, list[Run], list[str]]:
    """The reference job of a sweep and every other usable job, labelled by ablation.

    Returns (reference, others, notes); notes say which jobs were skipped and why.
    """
    sweep = Path(sweep)
    if not sweep.is_dir():
        raise ReconError(f"{sweep}: sweep folder not found")
    jobs, notes = [], []
    for job in sorted((p for p in sweep.iterdir() if p.is_dir()), key=_job_order):
        if not (job / STATUS_FILE).is_file() and not (job / SCENES_DIR).is_dir():
            continue
        run = read_run(job)
        if not run.ok:
            notes.append(f"skipped job {job.name}: status.json says it did not finish ok")
        elif not run.scenes:
            notes.append(f"skipped job {job.name}: no scene results under {SCENES_DIR}/")
        else:
            jobs.append(run)
    refs = [r for r in jobs if r.ablation == reference_ablation]
    if not refs:
        found = sorted({str(r.ablation) for r in jobs})
        raise input_error(sweep, "reference ablation", reference_ablation,
                          f"the ablation of one usable job (found {found})")
    if len(refs) > 1:
        raise ReconError(f"{sweep}: {len(refs)} jobs carry the reference ablation "
                         f"'{reference_ablation}' ({', '.join(r.path.name for r in refs)}); "
                         "compare chosen runs with --a and --b instead")
    others = [r for r in jobs if r is not refs[0]]
    if not others:
        raise ReconError(f"{sweep}: no usable job other than the reference "
                         f"'{reference_ablation}' to compare against")
    names = [r.ablation or r.path.name for r in others]
    others = [relabel(r, name if names.count(name) == 1 else f"{name} (job {r.path.name})")
              for r, name in zip(others, names, strict=True)]
    return relabel(refs[0], reference_ablation), others, notes


def relabel(run: Run, label: str) -> Run:
    """The same run under another label."""
    return Run(run.path, label, run.method, run.ablation, run.ok, run.scenes)


def _job_order(path: Path) -> tuple[int, str]:
    return (int(path.name), "") if path.name.isdigit() else (1 << 30, path.name)
