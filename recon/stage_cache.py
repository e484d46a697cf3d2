"""Share optimisation-stage results between jobs through the disk cache.

A stage is deterministic given its inputs (meshes, poses, masks, camera) and its settings,
so its outcome — the final parameters and the loss history — is stored under a content key
of exactly those. Jobs of a sweep that reach a stage with the same inputs (the human stage
does not depend on τ; ablations of one stage leave the others' inputs unchanged) reuse it.
A reused stage replays its loss history to the tracker, so recordings stay complete: the
meshes the stage handed to the tracker (every ``log_every`` iterations, at most
``MAX_SNAPSHOTS`` of them) are stored with the result and replayed at their iterations, and
the final meshes are recomputed from the restored state. The stage record's ``meta`` (e.g.
the depth-search choices) is stored too, and a reused record says ``meta["cached"] = True``
so its time is never taken for the stage's.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import importlib.util
import json
from collections.abc import Callable
from functools import cache, lru_cache
from pathlib import Path

import numpy as np
import torch

from recon.cache import DiskCache, content_key
from recon.optimize.common import IterationCallback, StageRecord, Timer
from recon.optimize.state import ObjectFit, Person

_PERSON_PARAMS = ("omega", "dt", "log_s")
_METHOD_CODE = ("optimize", "losses", "render", "perception", "bodies", "objects", "extras")
# the module each cached stage runs: its result depends on the sources that module imports,
# directly or not (its import closure inside ``recon``), and on nothing else but its inputs
STAGE_MODULES = {"humans": "recon.optimize.humans", "joint": "recon.optimize.joint",
                 "object_fits": "recon.optimize.objects", "sdf": "recon.losses.sdf",
                 "inpaint": "recon.perception.inpaint",
                 "ground": "recon.pipeline_parts"}  # ours' ground_first (with its contacts)


@lru_cache(maxsize=1)
def method_code_version() -> str:
    """A hash of every source a method's result can depend on (the code version an imported
    job records)."""
    import recon

    base = Path(recon.__file__).parent
    h = hashlib.sha256()
    files = [f for pkg in _METHOD_CODE for f in sorted((base / pkg).glob("*.py"))]
    for f in [*files, *sorted(base.glob("pipeline*.py")), base / "stage_cache.py"]:
        h.update(str(f.relative_to(base)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _module_file(base: Path, top: str, name: str) -> Path | None:
    """The source of module ``<top>.<...>`` under ``base`` (a package's ``__init__.py``), None
    for a module of another package."""
    parts = name.split(".")
    if parts[0] != top:
        return None
    path = base.joinpath(*parts[1:])
    if path.with_suffix(".py").is_file():
        return path.with_suffix(".py")
    if (path / "__init__.py").is_file():
        return path / "__init__.py"
    return None


def _imported(source: Path, name: str, is_package: bool) -> set[str]:
    """The modules a source imports anywhere in it (inside functions too); ``from a import b``
    names both ``a`` and ``a.b`` (the second counts only when it is a module)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(source.read_text(), str(source))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against this module's package
                package = name.split(".")
                package = package[:len(package) - node.level + (1 if is_package else 0)]
                module = ".".join(package + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            out.add(module)
            out.update(f"{module}.{alias.name}" for alias in node.names)
    return out


@cache
def import_closure(root: str, base: Path | None = None) -> tuple[Path, ...]:
    """The sources of ``root``'s top package (under ``base``; default: where it is installed)
    that module ``root`` runs: itself, what it imports (found by reading the sources, not by
    importing them), transitively, and the ``__init__.py`` of every package on the way (their
    bytes; what a package's ``__init__`` imports is followed only when something imports from
    the package itself)."""
    top = root.split(".")[0]
    if base is None:
        spec = importlib.util.find_spec(top)
        base = Path(next(iter(spec.submodule_search_locations)))
    seen: dict[str, Path] = {}
    todo = [root]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        source = _module_file(base, top, name)
        if source is None:
            continue
        seen[name] = source
        todo.extend(_imported(source, name, source.name == "__init__.py"))
    files = set(seen.values())
    for name in list(seen):
        parts = name.split(".")
        for k in range(1, len(parts)):
            init = base.joinpath(*parts[1:k], "__init__.py")
            if init.is_file():
                files.add(init)
    return tuple(sorted(files))


@cache
def stage_code_version(stage: str) -> str:
    """A hash of the sources stage ``stage`` runs (``STAGE_MODULES``) and of this module: a
    cached result made by other code is never reused, and an edit elsewhere (e.g. to the
    joint stage) keeps the other stages' results (e.g. the object fits)."""
    import recon

    base = Path(recon.__file__).parent
    h = hashlib.sha256(stage.encode())
    for f in sorted({*import_closure(STAGE_MODULES[stage]), Path(__file__).resolve()}):
        h.update(str(f.resolve().relative_to(base.resolve())).encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


_OBJECT_PARAMS = ("omega", "uvl", "log_s")


def parts_key(parts: dict) -> list:
    """Part name, vertex ids (an array), ... flat: ``content_key`` hashes an array's bytes
    only where it is a top-level part (nested ones go through ``str``, which elides)."""
    out: list = []
    for name, ids in sorted(parts.items()):
        out += [name, ids.cpu().numpy() if torch.is_tensor(ids) else np.asarray(ids)]
    return out


def _person_key(p: Person) -> list:
    return [p.id, p.body_full.detach().cpu().numpy(), p.body_proxy.detach().cpu().numpy(),
            p.faces.cpu().numpy(), p.proxy_faces.cpu().numpy(), *parts_key(p.part_ids),
            p.R0.cpu().numpy(), p.t0.cpu().numpy(),
            *[getattr(p, k).detach().cpu().numpy() for k in _PERSON_PARAMS],
            p.mask if p.mask is not None else "no mask", p.scale_ref]


def _object_key(o: ObjectFit) -> list:
    pose = o.pose
    return [o.exemplar, o.category, o.vertices.cpu().numpy(), o.faces.cpu().numpy(),
            *parts_key(o.part_ids), canonical(o.contacts), o.extent, pose.R0.cpu().numpy(),
            *[getattr(pose, k).detach().cpu().numpy() for k in _OBJECT_PARAMS],
            o.target, o.eta, o.visible_mask, o.scale_mean, o.scale_std, list(o.occluders)]


def canonical(value) -> str:
    """A repr that is the same in every process: sets are sorted (a set's iteration order
    depends on the process's string-hash seed), dataclasses and mappings by field."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = ", ".join(f"{f.name}={canonical(getattr(value, f.name))}"
                           for f in dataclasses.fields(value))
        return f"{type(value).__name__}({fields})"
    if isinstance(value, set | frozenset):
        return "{" + ", ".join(sorted(canonical(v) for v in value)) + "}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{canonical(k)}: {canonical(v)}"
                               for k, v in sorted(value.items(), key=lambda kv: repr(kv[0]))) + "}"
    if isinstance(value, list | tuple):
        return ("[" if isinstance(value, list) else "(") + ", ".join(
            canonical(v) for v in value) + ("]" if isinstance(value, list) else ")")
    return repr(value)


def stage_key(name: str, people: list[Person], objects: list[ObjectFit], camera,
              settings) -> str:
    parts: list = [name, stage_code_version(name), camera.K, [camera.width, camera.height],
                   canonical(settings)]
    for p in people:
        parts += _person_key(p)
    for o in objects:
        parts += _object_key(o)
    return content_key(*parts)


MAX_SNAPSHOTS = 6  # meshes of a stage kept for replay (evenly spread over those logged)


def _state(people: list[Person], objects: list[ObjectFit], record: StageRecord,
           snapshots: dict[int, dict[str, np.ndarray]]) -> dict:
    """The stage's outcome as arrays; logged meshes are kept as float16 offsets from the final
    state (a few mm at most for a replay), at most MAX_SNAPSHOTS of them."""
    out: dict[str, np.ndarray] = {"seconds": np.array(record.seconds),
                                  "meta": np.array(json.dumps(record.meta, default=float))}
    final = final_meshes(people, objects)
    logged = sorted(snapshots)
    if len(logged) > MAX_SNAPSHOTS:
        picks = np.unique(np.linspace(0, len(logged) - 1, MAX_SNAPSHOTS).round().astype(int))
        logged = [logged[i] for i in picks]
    for it in logged:
        for instance, vertices in snapshots[it].items():
            if instance in final and np.shape(vertices) == final[instance].shape:
                offset = np.asarray(vertices, np.float32) - final[instance]
                out[f"mesh/{it}/{instance}"] = offset.astype(np.float16)
    for k, p in enumerate(people):
        for name in _PERSON_PARAMS:
            out[f"p{k}/{name}"] = getattr(p, name).detach().cpu().numpy()
    for k, o in enumerate(objects):
        for name in _OBJECT_PARAMS:
            out[f"o{k}/{name}"] = getattr(o.pose, name).detach().cpu().numpy()
    for term, values in record.history.items():
        out[f"history/{term}"] = np.asarray(values, dtype=np.float64)
    return out


def _restore(data: dict, people: list[Person], objects: list[ObjectFit], name: str,
             seconds: float) -> StageRecord:
    for k, p in enumerate(people):
        device, dtype = p.t0.device, p.t0.dtype
        for key in _PERSON_PARAMS:
            setattr(p, key, torch.as_tensor(data[f"p{k}/{key}"], dtype=dtype, device=device))
    for k, o in enumerate(objects):
        device, dtype = o.vertices.device, o.vertices.dtype
        for key in _OBJECT_PARAMS:
            setattr(o.pose, key, torch.as_tensor(data[f"o{k}/{key}"], dtype=dtype,
                                                 device=device))
    record = StageRecord(name, seconds)
    for key, values in data.items():
        if key.startswith("history/"):
            record.history[key.split("/", 1)[1]] = [float(v) for v in values]
    if "meta" in data:
        record.meta = dict(json.loads(str(data["meta"])))
    return record


def stored_meshes(data: dict, final: dict[str, np.ndarray]) -> dict[int, dict[str, np.ndarray]]:
    """iteration -> instance id -> (V, 3) vertices the stage logged when it ran (from their
    stored offsets to the ``final`` meshes)."""
    out: dict[int, dict[str, np.ndarray]] = {}
    for key, values in data.items():
        if key.startswith("mesh/"):
            _, it, instance = key.split("/", 2)
            if instance in final:
                out.setdefault(int(it), {})[instance] = (
                    final[instance] + np.asarray(values, np.float32))
    return out


def final_meshes(people: list[Person], objects: list[ObjectFit]) -> dict[str, np.ndarray]:
    """instance id -> (V, 3) camera-frame vertices of the current state."""
    with torch.no_grad():
        out = {p.id: p.world("full").cpu().numpy() for p in people}
        out.update({o.id: o.world().cpu().numpy() for o in objects})
    return out


def run_stage(name: str, run: Callable[[IterationCallback | None], StageRecord],
              people: list[Person], objects: list[ObjectFit], camera, settings,
              cache: DiskCache | None, callback: IterationCallback | None) -> StageRecord:
    """``run(callback)`` unless the cache holds this stage for these inputs and settings;
    either way the people and objects end in the stage's final state."""
    if cache is None or not cache.enabled:
        return run(callback)
    key = stage_key(name, people, objects, camera, settings)
    computed: list[StageRecord] = []
    snapshots: dict[int, dict[str, np.ndarray]] = {}

    def keep(stage: str, it: int, terms: dict[str, float],
             meshes: dict[str, np.ndarray] | None) -> None:
        if meshes:
            snapshots[it] = {k: np.asarray(v) for k, v in meshes.items()}
        if callback is not None:
            callback(stage, it, terms, meshes)

    def compute() -> dict[str, np.ndarray]:
        record = run(keep if callback is not None else None)
        computed.append(record)
        return _state(people, objects, record, snapshots)

    with Timer() as timer:
        data = cache.get_or_compute(f"stage_{name}", key, compute)
    if computed:
        return computed[0]
    record = _restore(data, people, objects, name, timer.seconds)
    record.meta.update({"cached": True, "computed_seconds": float(data["seconds"])})
    if callback is not None:
        final = final_meshes(people, objects)
        replay(name, record, stored_meshes(data, final), final, callback)
    return record


def replay(name: str, record: StageRecord, meshes: dict[int, dict[str, np.ndarray]],
           final: dict[str, np.ndarray], callback: IterationCallback) -> None:
    """Hand a reused stage's history to ``callback`` as if it ran: the stored meshes at their
    iterations, the final state's meshes at the last one (also when none were stored)."""
    terms = list(record.history)
    count = len(record.history[terms[0]]) if terms else 0
    for it in range(count):
        logged = final if it == count - 1 else meshes.get(it)
        callback(name, it, {t: record.history[t][it] for t in terms}, logged)
    if count == 0 and final:
        callback(name, 0, {}, final)
