"""``recon-aggregate``: every job of a sweep in one tidy table.

    recon-aggregate multirun/sweep                 # writes multirun/sweep/sweep.csv
    recon-aggregate multirun/sweep -o sweep.parquet
    recon-aggregate multirun/sweep --summary summary.csv   # also: per row, mean and median

A sweep folder holds one job folder per job (``status.json``, ``.hydra/config.yaml``,
``metrics.csv``; see :mod:`recon.harness`); a single job folder is a sweep of one. The table
has one row per job x scene x metric with columns ``job, method, ablation, tau, seed, scene,
metric, value, status``; a metric that is not available has an empty value (NaN), never 0.
Failed jobs are listed apart with their error; a missing or corrupt file is reported with its
path and never stops the other jobs from loading. ``--summary`` writes one line per row x
metric (n scenes, mean, median), jobs with the same resolved method, data and code merged
into one row (:mod:`eval.rows`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from eval.identity import job_identity
from recon.errors import ReconError
from recon.harness.layout import JobLayout
from recon.harness.status import JobStatus, SceneStatus

COLUMNS = ("job", "method", "ablation", "tau", "seed", "scene", "metric", "value", "status")
CONFIG_FILE = Path(".hydra") / "config.yaml"
OVERRIDES_FILE = Path(".hydra") / "overrides.yaml"
MULTIRUN_FILE = "multirun.yaml"
DEFAULT_OUTPUT = "sweep.csv"
FORMATS = (".csv", ".parquet")


@dataclass(frozen=True)
class Job:
    """One job folder as read back: its identity, its status and how it ran."""

    name: str
    path: Path
    status: str  # ok | partial | failed | running | unknown (no readable status.json)
    method: str | None
    ablation: str | None
    tau: float | None
    seed: int | None
    error: str | None = None
    seconds: float | None = None
    scenes: tuple[SceneStatus, ...] = ()
    overrides: tuple[str, ...] = ()
    code_version: str | None = None
    versions: dict[str, str | None] = field(default_factory=dict)
    started: str | None = None
    finished: str | None = None
    group: str | None = None  # the ablation's group (``ablation.group``: paper | extra)
    data_root: Path | None = None  # where the job's scene folders (and their gt/) are
    run_key: str | None = None  # status.json's run_key (resolved config + code)
    identity: str | None = None  # what it computes, whatever scenes it ran: eval.identity

    @property
    def scene_names(self) -> frozenset[str]:
        """The scenes the job ran (status.json's, failed ones included)."""
        return frozenset(s.name for s in self.scenes)

    @property
    def label(self) -> str:
        tau = "?" if self.tau is None else f"{self.tau:g}"
        return f"{self.method or '?'} / {self.ablation or '?'} / τ={tau}"

    @property
    def usable(self) -> bool:
        return self.status in ("ok", "partial", "unknown")


@dataclass(frozen=True)
class FailedJob:
    job: str
    error: str


@dataclass(frozen=True)
class SweepTable:
    """A sweep read back: the tidy metrics table, the jobs, the failures and the problems."""

    root: Path
    table: pd.DataFrame  # columns COLUMNS
    jobs: tuple[Job, ...]
    failed: tuple[FailedJob, ...]
    problems: tuple[str, ...]  # missing or corrupt files, each naming its path
    commands: tuple[str, ...]  # the recon-run command line(s) that made the sweep
    kinds: dict[str, str] = field(default_factory=dict)  # scene -> kind (gt meta "kind")
    merged: dict[str, tuple[str, ...]] = field(default_factory=dict)  # row job -> merged jobs
    merge_notes: tuple[str, ...] = ()  # values that differed between merged jobs

    def job(self, name: str) -> Job:
        for job in self.jobs:
            if job.name == name:
                return job
        raise ReconError(f"{self.root}: no job named '{name}'")

    def save(self, path: str | Path) -> Path:
        return save_table(self.table, path)


def is_job_folder(folder: Path) -> bool:
    return any((folder / p).exists() for p in ("status.json", CONFIG_FILE, "metrics.csv"))


def load_sweep(path: str | Path) -> SweepTable:
    """Read a sweep folder (or a single job folder); raises :class:`ReconError` only when
    the folder is missing or holds no job folder at all."""
    root = Path(path)
    if not root.is_dir():
        raise ReconError(f"{root}: sweep folder not found; expected a folder of job folders "
                         "(multirun/<name>) or one job folder")
    folders = [root] if is_job_folder(root) else sorted(
        p for p in root.iterdir() if p.is_dir() and is_job_folder(p))
    if not folders:
        raise ReconError(f"{root}: no job folders (subfolders with status.json, "
                         f"{CONFIG_FILE} or metrics.csv); expected a folder written by "
                         "recon-run -m")
    problems: list[str] = []
    jobs, frames = [], []
    for folder in folders:
        job = read_job(folder, problems)
        jobs.append(job)
        frames.append(_job_rows(job, problems))
    table = pd.concat(frames, ignore_index=True) if frames else _empty()
    failed = tuple(FailedJob(j.name, j.error or f"did not finish (status.json says "
                             f"'{j.status}')") for j in jobs if not j.usable)
    return SweepTable(root, table, tuple(jobs), failed, tuple(problems),
                      sweep_commands(root, jobs, problems), scene_kinds(jobs, table))


def read_job(folder: Path, problems: list[str]) -> Job:
    """One job folder; what cannot be read is added to ``problems`` and left out."""
    layout = JobLayout(folder)
    name = folder.name
    status = _read_status(layout.status, problems)
    config = _read_yaml(folder / CONFIG_FILE, problems, required=status is None)
    config = config if isinstance(config, dict) else {}
    overrides = _read_yaml(folder / OVERRIDES_FILE, problems, required=False)
    overrides = tuple(str(o) for o in overrides) if isinstance(overrides, list) else ()
    method = _dig(config, "method.name") or (status.method if status else None)
    ablation = _dig(config, "ablation.name") or (status.ablation if status else None)
    tau = _number(_dig(config, "occlusion.iou_threshold"))
    if tau is None and status is not None:
        tau = _number(status.iou_threshold)
    seed = _number(_dig(config, "optim.seed"))
    group = _dig(config, "ablation.group")
    code = status.code_version if status is not None else None
    extra = {"group": None if group is None else str(group),
             "data_root": _data_root(config),
             "run_key": (status.run_key or None) if status is not None else None,
             "identity": job_identity(config, code) if config and code else None}
    if status is None:
        return Job(name, folder, "unknown", method, ablation, tau,
                   None if seed is None else int(seed), overrides=overrides, **extra)
    return Job(name, folder, status.status, method, ablation, tau,
               None if seed is None else int(seed), status.error, status.seconds,
               status.scenes, status.overrides or overrides, status.code_version,
               dict(status.versions), status.started, status.finished, **extra)


def _data_root(config: dict) -> Path | None:
    """``data.root`` of a resolved config; the built-in suite's folder when it is null (only
    when that folder exists: reading a sweep never generates a suite)."""
    if not config:
        return None
    root = _dig(config, "data.root")
    if root is None:
        from omegaconf import OmegaConf

        from recon.data.suite import DEFAULT_SUITE, suite_root

        cache_dir = _dig(config, "cache.dir")
        if isinstance(cache_dir, str) and "${" in cache_dir:  # as saved: not yet resolved
            cache_dir = OmegaConf.create({"v": cache_dir}).v
        try:
            folder = suite_root(_dig(config, "data.suite") or DEFAULT_SUITE,
                                _dig(config, "data.split"), cache_dir)
        except ReconError:
            return None
        return folder if folder.is_dir() else None
    return Path(str(root)).expanduser()


def scene_kinds(jobs: list[Job], table: pd.DataFrame) -> dict[str, str]:
    """Scene -> kind (``meta.kind`` of the ground truth's scene.json: hh, ho, mixed,
    occluded) for the scenes whose ground truth can be found; the others have none."""
    scenes = {s.name for j in jobs for s in j.scenes} | set(table["scene"])
    roots = list(dict.fromkeys(j.data_root for j in jobs if j.data_root is not None))
    kinds: dict[str, str] = {}
    for scene in sorted(scenes):
        for root in roots:
            path = root / str(scene) / "gt" / "scene.json"
            try:
                kind = json.loads(path.read_text()).get("meta", {}).get("kind")
            except (OSError, ValueError, AttributeError):
                continue
            if kind:
                kinds[str(scene)] = str(kind)
                break
    return kinds


def _read_status(path: Path, problems: list[str]) -> JobStatus | None:
    if not path.is_file():
        problems.append(f"{path}: missing; the job's status is unknown")
        return None
    try:
        doc = json.loads(path.read_text())
        if not isinstance(doc, dict):
            raise TypeError(f"a JSON {type(doc).__name__}, expected an object")
        return JobStatus.from_json(doc)
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError) as err:
        problems.append(f"{path}: cannot be read as a job status ({type(err).__name__}: "
                        f"{err}); expected the status.json that recon-run writes")
        return None


def _read_yaml(path: Path, problems: list[str], required: bool) -> Any:
    if not path.is_file():
        if required:
            problems.append(f"{path}: missing; method, ablation and τ are unknown")
        return None
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        problems.append(f"{path}: not valid YAML ({str(err).splitlines()[0]})")
        return None


def _dig(doc: dict, dotted: str) -> Any:
    node: Any = doc
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _empty() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=float if c in ("tau", "value") else object)
                         for c in COLUMNS})


def _job_rows(job: Job, problems: list[str]) -> pd.DataFrame:
    path = JobLayout(job.path).metrics_csv
    if not path.is_file():
        if job.usable:
            problems.append(f"{path}: missing; job '{job.name}' contributes no metrics")
        return _empty()
    try:
        raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        problems.append(f"{path}: not a readable CSV ({str(err).splitlines()[0]})")
        return _empty()
    missing = [c for c in ("scene", "metric", "value") if c not in raw.columns]
    if missing:
        problems.append(f"{path}: header {list(raw.columns)} lacks columns {missing}; expected "
                        "scene, metric, value")
        return _empty()
    values = pd.to_numeric(raw["value"].str.strip().replace("", "nan"), errors="coerce")
    bad = values.isna() & ~raw["value"].str.strip().str.lower().isin(("", "nan"))
    for index in raw.index[bad]:
        problems.append(f"{path}: line {index + 2}, field 'value' is {raw['value'][index]!r}; "
                        "expected a number or empty (not available); row left out")
    raw, values = raw[~bad], values[~bad]
    return pd.DataFrame({"job": job.name, "method": job.method, "ablation": job.ablation,
                         "tau": job.tau, "seed": job.seed, "scene": raw["scene"],
                         "metric": raw["metric"], "value": values.astype(float),
                         "status": job.status}, columns=list(COLUMNS))


def sweep_commands(root: Path, jobs: list[Job], problems: list[str]) -> tuple[str, ...]:
    """Every ``recon-run`` command that made the sweep's jobs.

    Hydra's multirun.yaml holds only the last ``-m`` sweep written into the folder; the jobs
    it does not cover (earlier sweeps into the same folder) are grouped by their own saved
    overrides into as few ``-m`` commands as reproduce exactly those jobs.
    """
    commands: list[str] = []
    left = list(jobs)
    multirun = root / MULTIRUN_FILE
    if multirun.is_file():
        doc = _read_yaml(multirun, problems, required=True)
        task = _dig(doc, "hydra.overrides.task") if isinstance(doc, dict) else None
        extra = _dig(doc, "hydra.overrides.hydra") if isinstance(doc, dict) else None
        if isinstance(task, list):
            hydra = [str(o) for o in extra or [] if str(o) != "hydra.mode=MULTIRUN"]
            commands.append(command_line(["-m", *hydra, *map(str, task)]))
            left = [j for j in jobs if not _covered(j.overrides, [str(t) for t in task])]
        else:
            problems.append(f"{multirun}: field 'hydra.overrides.task' is missing; expected "
                            "Hydra's list of sweep overrides")
    return tuple(dict.fromkeys(commands + _grouped_commands(left)))


def _split(override: str) -> tuple[str, str]:
    key, _, value = override.partition("=")
    return key, value


def _covered(job_overrides: tuple[str, ...], sweep: list[str]) -> bool:
    """Whether a job with these overrides is one of the jobs of the ``-m`` sweep ``sweep``."""
    if not job_overrides:
        return False
    choices = {}
    for o in sweep:
        key, value = _split(o)
        choices[key] = None if value.startswith("glob(") else _values(value)
    mine = dict(_split(o) for o in job_overrides)
    if set(mine) != set(choices):
        return False
    return all(choices[k] is None or v in choices[k] for k, v in mine.items())


def _values(value: str) -> list[str]:
    """The values of a sweep override ``a,b,c`` (Hydra's choice sweep, brackets kept)."""
    if value.startswith(("[", "{")) or "," not in value:
        return [value]
    return value.split(",")


def _grouped_commands(jobs: list[Job]) -> list[str]:
    """Jobs with the same override keys -> one ``-m`` command when their values form a full
    product (so the command makes exactly them), else one command per job."""
    groups: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for job in jobs:
        if job.overrides:
            pairs = dict(_split(o) for o in job.overrides)
            groups.setdefault(tuple(pairs), []).append(pairs)
    out = []
    for keys, members in groups.items():
        values = {k: list(dict.fromkeys(m[k] for m in members)) for k in keys}
        unique = {tuple(m[k] for k in keys) for m in members}
        if math.prod(len(v) for v in values.values()) == len(unique) and len(unique) > 1 \
                and not any("," in v for vs in values.values() for v in vs):
            out.append(command_line(["-m", *[f"{k}={','.join(values[k])}" for k in keys]]))
        else:
            sweep = ["-m"] if len(unique) > 1 else []
            out += [command_line([*sweep, *[f"{k}={m[k]}" for k in keys]]) for m in members]
    return out


def command_line(args: list[str]) -> str:
    import shlex

    return " ".join(["recon-run", *(shlex.quote(a) for a in args)])


def save_table(table: pd.DataFrame, path: str | Path) -> Path:
    """Write ``table`` as CSV or Parquet, chosen by the file's extension."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ReconError(f"{path}: extension '{path.suffix}' is not supported; expected one "
                         f"of {', '.join(FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".csv":
        table.to_csv(path, index=False)
    else:
        table.to_parquet(path, index=False)
    return path


def read_table(path: str | Path) -> pd.DataFrame:
    """A table written by :func:`save_table` (CSV or Parquet)."""
    path = Path(path)
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a table from recon-aggregate")
    if path.suffix.lower() == ".parquet":
        return pd.read_parquet(path)
    return pd.read_csv(path)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recon-aggregate",
        description="Collect the metrics of every job of a sweep (or of one job folder) into "
                    "one table: job, method, ablation, tau, seed, scene, metric, value, status.")
    parser.add_argument("sweep", help="sweep folder (multirun/<name>) or one job folder")
    parser.add_argument("-o", "--output", help=f"output table, .csv or .parquet (default "
                                               f"SWEEP/{DEFAULT_OUTPUT})")
    parser.add_argument("--summary", metavar="FILE",
                        help="also write per row (duplicate jobs merged) x metric the number "
                             "of scenes, mean and median, .csv or .parquet")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        sweep = load_sweep(args.sweep)
        out = sweep.save(args.output or Path(args.sweep) / DEFAULT_OUTPUT)
        if args.summary:
            from eval.rows import row_summary

            save_table(row_summary(sweep), args.summary)
    except ReconError as err:
        print(f"recon-aggregate: error: {err}", file=sys.stderr)
        return 2
    for problem in sweep.problems:
        print(f"recon-aggregate: warning: {problem}", file=sys.stderr)
    for failed in sweep.failed:
        print(f"recon-aggregate: failed job {failed.job}: {failed.error}", file=sys.stderr)
    n_ok = sum(j.usable for j in sweep.jobs)
    print(f"wrote {len(sweep.table)} rows from {n_ok} of {len(sweep.jobs)} jobs "
          f"({len(sweep.failed)} failed) to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
