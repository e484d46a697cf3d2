"""Assemble a sweep's markdown report and the PNGs in the folder beside it."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from urllib.parse import quote

from eval.aggregate import Job, SweepTable, load_sweep
from eval.forced_choice import write_responses
from eval.metrics import METRIC_DESCRIPTIONS
from eval.report import ablation, per_scene, photos, plots, robust, tables, versus
from eval.report.pictures import render_gallery, worst_scenes
from eval.report.stats import number
from eval.rows import merge_duplicates
from recon.errors import ReconError

DEFAULT_TAU = 0.3
RESPONSES_FILE = "proxy_responses.csv"
VERSUS_RESPONSES_FILE = "proxy_responses_versus.csv"


@dataclass(frozen=True)
class ReportOptions:
    pictures: int = 2  # worst scenes per headline metric in the gallery (0: none)
    picture_size: int = 384
    judge_basis: str = "auto"  # see eval.report.judge (auto: ground truth where it exists)
    seed: int = 0  # side assignment of the proxy-judge trials
    studies: tuple[str, ...] = ()  # study folders whose people's answers go into Table 2
    command: str | None = None  # the recon-report command line, listed with the run commands
    tie: float = 0.01  # per-scene centroid differences up to this (m) are ties


@dataclass(frozen=True)
class Report:
    path: Path
    files: tuple[Path, ...]  # PNGs and the proxy responses, in the files folder
    problems: tuple[str, ...]


def files_folder(output: Path) -> Path:
    return output.with_name(f"{output.stem}_files")


def representative_job(sweep: SweepTable) -> Job | None:
    """The job pictures and loss curves come from: ``full`` of method ``ours`` at the τ
    nearest 0.3 when there is one, else the usable job with the most ok scenes."""
    jobs = tables.usable_jobs(sweep)
    if not jobs:
        return None

    def rank(j: Job) -> tuple:
        tau = abs(j.tau - DEFAULT_TAU) if j.tau is not None else math.inf
        return (j.ablation != "full", j.method != "ours", tau,
                -sum(s.status == "ok" for s in j.scenes), j.name)

    return min(jobs, key=rank)


def _link(path: Path, base: Path) -> str:
    """``path`` relative to the report's folder, as a URL path (spaces and the like quoted)."""
    return quote(Path(os.path.relpath(path, base)).as_posix())


def _joined(values: set, limit: int | None = None) -> str:
    shown = sorted(str(v) for v in values if v is not None)
    if limit is not None and len(shown) > limit:
        shown = shown[:limit] + [f"… {len(shown) - limit} more"]
    return ", ".join(shown) if shown else "n/a"


def header(sweep: SweepTable, generated: str, command: str | None = None) -> str:
    jobs = sweep.jobs
    states = {s: sum(j.status == s for j in jobs) for s in ("ok", "partial", "failed")}
    other = len(jobs) - sum(states.values())
    scenes = {s.name for j in jobs for s in j.scenes} | set(sweep.table["scene"])
    taus = {f"{j.tau:g}" for j in jobs if j.tau is not None}
    lines = [f"# Sweep report: `{sweep.root.resolve().name}`", "",
             f"Generated {generated} from `{sweep.root}`.", "", "## What was run", "",
             f"- jobs: {len(jobs)} ({states['ok']} ok, {states['partial']} partial, "
             f"{states['failed']} failed" + (f", {other} other" if other else "") + ")",
             f"- scenes: {len(scenes)} ({_joined(scenes, limit=12)})",
             f"- methods: {_joined({j.method for j in jobs})}",
             f"- ablations: {_joined({j.ablation for j in jobs})}",
             f"- τ (occlusion.iou_threshold): {_joined(taus)}",
             f"- seeds (optim.seed): {_joined({j.seed for j in jobs})}",
             f"- code version: {_joined({j.code_version for j in jobs})}", "",
             "Command line" + ("s" if len(sweep.commands) > 1 else "") +
             " that made these jobs (Hydra's multirun.yaml for the last sweep into the folder, "
             "each job's saved overrides for the others) and this report:", "", "```sh",
             *sweep.commands, *([command] if command else []), "```", ""]
    versions: dict[str, set] = {}
    for j in jobs:
        for package, version in j.versions.items():
            versions.setdefault(package, set()).add(version or "not installed")
    if versions:
        lines += ["| package | version |", "|---|---|"]
        lines += [f"| {p} | {_joined(v)} |" for p, v in versions.items()]
        lines.append("")
    lines += ["### Jobs", "", tables.job_table(sweep)]
    return "\n".join(lines)


def _save_responses(responses, folder: Path, name: str, files: list[Path]) -> str:
    if not responses:
        return ""
    path = write_responses(responses, _mkdir(folder) / name)
    files.append(path)
    return (f"The automatic judgements are saved as a responses file: "
            f"`{_link(path, folder.parent)}` (raters `proxy:<basis>`).\n")


def _versus_section(sweep: SweepTable, folder: Path, options: ReportOptions,
                    files: list[Path]) -> str:
    rows, notes = versus.versus_rows(sweep, options.judge_basis, options.seed)
    text = ["## Table 2: `ours` against each baseline", "",
            versus.versus_table(rows, options.judge_basis, options.seed),
            _save_responses([r for row in rows for r in row.responses], folder,
                            VERSUS_RESPONSES_FILE, files),
            "### The user study", "", versus.study_section(options.studies)]
    text += [f"- {n}" for n in notes]
    return "\n".join(text) + "\n"


def _ablation_section(sweep: SweepTable, folder: Path, options: ReportOptions,
                      files: list[Path]) -> str:
    rows, notes = ablation.ablation_rows(sweep, options.judge_basis, options.seed)
    text = ["## Table 3: ablations against `full`", "",
            ablation.ablation_table(rows, options.judge_basis, options.seed),
            _save_responses(ablation.all_responses(rows), folder, RESPONSES_FILE, files)]
    text += [f"- {n}" for n in notes]
    return "\n".join(text) + "\n"


def _tau_section(sweep: SweepTable, folder: Path, files: list[Path]) -> str:
    path = folder / "tau_sweep.png"
    metrics = plots.tau_plot(sweep, path)
    if metrics is None:
        taus = ", ".join(f"{t:g}" for t in plots.tau_values(sweep)) or "none"
        return ("## τ sweep\n\nNo method / ablation has jobs at two τ values or more among "
                f"the jobs with results (τ: {taus}): no τ plot.\n")
    files.append(path)
    return (f"## τ sweep\n\n![metrics against τ]({_link(path, folder.parent)})\n\n"
            "Per method / ablation swept over τ (where several jobs share a τ, the one with "
            "the most scenes), the mean over the scenes every job of the sweep can be scored "
            "on (n) ± half the bootstrap 95 % interval; metrics "
            f"without any value are not drawn (plotted: {', '.join(metrics)}).\n\n"
            + plots.tau_table(sweep))


def _loss_section(job: Job | None, folder: Path, files: list[Path],
                  problems: list[str]) -> str:
    text = ["## Loss curves per stage", ""]
    if job is None:
        return "\n".join(text + ["No job finished with results.", ""])
    histories = plots.read_stage_histories(job, problems)
    text += [f"From job `{job.name}` ({job.label}): each term averaged over the job's ok scenes "
             "at each iteration (a scene whose stage stopped at rest holds its last value); "
             "one colour per term (total in black); log y axis clipped 6 decades below the "
             "largest value "
             "(points under it drawn on the floor as ▽, counted in the title); values ≤ 0 not "
             "drawn.", ""]
    quiet = []
    colours = plots.term_colours(sorted({t for rs in histories.values() for h in rs for t in h}))
    for stage, records in histories.items():
        curves = plots.average_curves(stage, records)
        drawn = curves.drawable()
        flat = [t for t in curves.terms if t not in drawn]
        if not drawn:
            quiet.append(f"{stage} (terms ≤ 0 throughout: {', '.join(flat)})" if flat
                         else stage)
            continue
        path = folder / f"loss_{plots.safe_name(stage)}.png"
        plots.loss_plot(curves, path, colours)  # a term keeps its colour in every stage
        files.append(path)
        text += [f"![loss curves of stage {stage}]({_link(path, folder.parent)})", ""]
        if flat:
            text += [f"Stage {stage}: terms ≤ 0 throughout, not drawn: {', '.join(flat)}.", ""]
    if quiet:
        text += [f"Stages without a loss curve to draw: {'; '.join(quiet)}.", ""]
    if not histories:
        text += ["No stage records (stages.json) found.", ""]
    return "\n".join(text)


def _picture_section(sweep: SweepTable, job: Job | None, folder: Path, options: ReportOptions,
                     files: list[Path], problems: list[str]) -> str:
    text = ["## Gallery: the worst scenes per headline metric", ""]
    entries = worst_scenes(sweep, job, options.pictures) if job is not None else []
    if not entries:
        return "\n".join(text + ["No pictures (none asked for, or no scene with both init/ "
                                 "and result/ and a headline metric).", ""])
    rendered = render_gallery(job, entries, folder, options.picture_size, problems)
    files += rendered.values()
    text += [f"Job `{job.name}` ({job.label}): per headline metric the {options.pictures} "
             "scene(s) with the worst value (highest error, lowest PCDR). Rows: initialisation, "
             "final result, ground truth (when the scene has one); columns: overlay on the input "
             "image, side view, top view. The side and top views of all rows share one 3D "
             "framing (so positions and sizes compare across rows), with the camera (dark "
             "pyramid) and the ground (slab under the lowest foot).", "",
             "| metric | rank | scene | kind | value |", "|---|---:|---|---|---:|"]
    text += [f"| {e.metric} | {e.rank} | {e.scene} | {sweep.kinds.get(e.scene, 'unknown')} | "
             f"{number(e.value)} |" for e in entries]
    text.append("")
    for scene, path in rendered.items():
        worst = ", ".join(f"worst {e.rank} by {e.metric}" for e in entries if e.scene == scene)
        text += [f"### Scene {scene}", "", f"{worst}.", "",
                 f"![{scene}: init, final and ground truth]({_link(path, folder.parent)})", ""]
    return "\n".join(text)


DEFINED_METRICS = (*tables.TABLE_METRICS, "trans_err_H_m", "trans_err_O_m",
                   "catastrophe_rate_H", "catastrophe_rate_O", "depth_rel_err_H",
                   "depth_rel_err_O")


def _definitions() -> str:
    lines = ["## Metric definitions", ""]
    lines += [f"- **{m}**: {METRIC_DESCRIPTIONS.get(m, '')}" for m in DEFINED_METRICS]
    lines += ["- **<metric>[<category>]**: the metric over the objects of one category.", "",
              "Definitions and the conventions behind them: `docs/metrics.md`."]
    return "\n".join(lines) + "\n"


def _mkdir(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def write_report(sweep_path: str | Path, output: str | Path | None = None,
                 options: ReportOptions = ReportOptions()) -> Report:
    """Read the sweep, write ``output`` (default ``SWEEP/report.md``) and its files folder."""
    sweep = load_sweep(sweep_path)
    output = Path(output) if output is not None else Path(sweep_path) / "report.md"
    if output.suffix.lower() != ".md":
        raise ReconError(f"{output}: extension '{output.suffix}'; expected a .md file")
    folder = files_folder(output)
    if folder.is_dir():  # the report owns this folder: drop files from an earlier report
        for old in [*folder.glob("*.png"), folder / RESPONSES_FILE,
                    folder / VERSUS_RESPONSES_FILE]:
            old.unlink(missing_ok=True)
    _mkdir(folder)
    files: list[Path] = []
    problems = list(sweep.problems)
    job = representative_job(sweep)
    rows = merge_duplicates(sweep)  # the tables' rows: duplicate jobs merged
    generated = datetime.now().astimezone().isoformat(timespec="seconds")
    photo = photos.is_photo_sweep(rows)
    by_kind = ("## Table 1 by object category\n\n" + photos.category_blocks(rows) if photo
               else "## Table 1 by scene kind\n\n" + tables.kind_blocks(rows))
    parts = [header(sweep, generated, options.command),
             "## Table 1: metrics per method (paired)\n\n" + tables.table1(rows)
             + (("\n" + photos.missing_rows(rows)) if photo else ""),
             "## Table 1b: medians, catastrophes and relative depth errors (paired)\n\n"
             + robust.robust_section(rows),
             "## Objects by category\n\n" + robust.category_section(rows),
             *([] if photo or not per_scene.has_ground_truth(rows) else
               ["## Per scene: where ours wins and loses\n\n"
                + per_scene.per_scene_section(rows, options.tie)]),
             by_kind,
             _versus_section(rows, folder, options, files),
             _ablation_section(rows, folder, options, files),
             _tau_section(rows, folder, files),
             _loss_section(job, folder, files, problems),
             _picture_section(sweep, job, folder, options, files, problems),
             "## Timings\n\n" + tables.timing_tables(sweep),
             "## Failed jobs and problems\n\n" + tables.failure_section(sweep, problems),
             _definitions()]
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text("\n".join(parts))
    return Report(output, tuple(files), tuple(problems))
