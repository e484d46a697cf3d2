"""The report's plots: metrics against τ, and loss curves per stage.

Figures are drawn with matplotlib's object API on the Agg canvas (no pyplot, no global
backend state), so reports build on machines without a display.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from eval.aggregate import Job, SweepTable
from eval.report.stats import summarise
from eval.report.tables import TABLE_METRICS, UNITS, bounds, paired, usable_jobs
from recon.harness.layout import JobLayout


def safe_name(name: str) -> str:
    """``name`` with anything but letters, digits, ``_ . -`` replaced, for a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def tau_values(sweep: SweepTable) -> list[float]:
    return sorted({j.tau for j in usable_jobs(sweep) if j.tau is not None})


def tau_lines(sweep: SweepTable) -> dict[str, list[Job]]:
    """The τ sweeps among the usable jobs: per ``method / ablation``, one job per τ (where
    several share a τ, the one with the most scored scenes: the sweep, not a smaller table
    job), kept when it has at least two τ values; each line's jobs sorted by τ."""
    by_line: dict[str, dict[float, Job]] = {}
    for job in usable_jobs(sweep):
        if job.tau is None:
            continue
        line = by_line.setdefault(f"{job.method} / {job.ablation}", {})
        held = line.get(job.tau)
        if held is None or _scene_count(sweep, job) > _scene_count(sweep, held):
            line[job.tau] = job
    return {name: [jobs[t] for t in sorted(jobs)] for name, jobs in sorted(by_line.items())
            if len(jobs) >= 2}


def _scene_count(sweep: SweepTable, job: Job) -> int:
    return int(sweep.table.loc[sweep.table["job"] == job.name, "scene"].nunique())


def tau_sweep_values(sweep: SweepTable
                     ) -> dict[str, dict[str, tuple[list[Job], list[str], dict[str, np.ndarray]]]]:
    """Per τ line (`tau_lines`) and metric: the line's jobs, the scenes every one of them
    can be scored on, and each job's values there."""
    return {name: {metric: (jobs, *paired(sweep, jobs, metric)) for metric in TABLE_METRICS}
            for name, jobs in tau_lines(sweep).items()}


def tau_plot(sweep: SweepTable, path: Path) -> list[str] | None:
    """Mean (± half the bootstrap 95 % interval) of each metric against τ, one line per τ
    sweep (`tau_lines`), each over the scenes every job of its line can be scored on; the
    metrics plotted, or None when no line has two τ values."""
    lines = tau_sweep_values(sweep)
    if not lines:
        return None
    series: dict[str, dict[str, list[tuple[float, float, float]]]] = {}
    counts: dict[str, list[str]] = {}
    for name, by_metric in lines.items():
        for metric, (jobs, scenes, values) in by_metric.items():
            if len(scenes) == 0:
                continue
            counts.setdefault(metric, []).append(str(len(scenes)))
            line = series.setdefault(metric, {}).setdefault(name, [])
            for job in jobs:
                s = summarise(values[job.name], bounds(metric))
                line.append((job.tau, s.mean, 0.0 if np.isnan(s.half_width) else s.half_width))
    metrics = [m for m in TABLE_METRICS if m in series]
    if not metrics:
        return None
    cols = min(4, len(metrics))
    rows = -(-len(metrics) // cols)
    fig = new_figure((4 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, metric in zip(axes.flat, metrics, strict=False):
        for name, points in sorted(series[metric].items()):
            x, y, err = (np.array(v) for v in zip(*points, strict=True))
            ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=name)
        ax.set_title(f"{metric} (n={'/'.join(counts[metric])})")
        ax.set_xlabel("τ (occlusion.iou_threshold)")
        ax.set_ylabel(UNITS.get(metric, ""))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return metrics


def tau_table(sweep: SweepTable) -> str:
    """The τ sweeps as a markdown table: per line and τ, each metric's mean over the scenes
    every job of the line can be scored on (n per metric in the header row of the line)."""
    metrics = list(TABLE_METRICS)
    head = ["| sweep | τ | job | " + " | ".join(metrics) + " |",
            "|---|---:|---|" + "---:|" * len(metrics)]
    body = []
    for name, by_metric in tau_sweep_values(sweep).items():
        jobs = by_metric[metrics[0]][0]
        cells: dict[str, dict[str, str]] = {j.name: {} for j in jobs}
        counts = []
        for metric in metrics:
            _, scenes, values = by_metric[metric]
            counts.append(f"n={len(scenes)}" if scenes else "n/a")
            for job in jobs:
                v = values[job.name]
                cells[job.name][metric] = f"{float(np.mean(v)):.3g}" if len(v) else "n/a"
        body.append(f"| {name} | | (scenes per metric) | " + " | ".join(counts) + " |")
        for job in jobs:
            body.append(f"| | {job.tau:g} | `{job.name}` | "
                        + " | ".join(cells[job.name][m] for m in metrics) + " |")
    return "\n".join(head + body) + "\n"


@dataclass(frozen=True)
class StageCurves:
    """Loss terms of one stage averaged over scenes: term -> (iterations,) mean values."""

    stage: str
    terms: dict[str, np.ndarray]
    n_scenes: int

    def drawable(self) -> list[str]:
        """Terms with a positive value somewhere (the others cannot show on a log axis)."""
        return [t for t, v in self.terms.items() if bool((v > 0).any())]


def ok_scenes(job: Job) -> list[str]:
    """The job's ok scenes by name; without a status (unknown), every scene folder it has."""
    if job.status == "unknown":
        folder = JobLayout(job.path).scenes
        return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
    return sorted(s.name for s in job.scenes if s.status == "ok")


def read_stage_histories(job: Job, problems: list[str]) -> dict[str, list[dict[str, list]]]:
    """stage -> one history dict per ok scene of ``job`` that has ``stages.json``."""
    layout = JobLayout(job.path)
    out: dict[str, list[dict[str, list]]] = {}
    for scene in ok_scenes(job):
        path = layout.stages(scene)
        try:
            records = json.loads(path.read_text())
            for record in records:
                history = record["history"]
                if not isinstance(history, dict):
                    raise TypeError(f"field 'history' of stage {record['name']!r} is not an "
                                    "object")
                out.setdefault(str(record["name"]), []).append(history)
        except FileNotFoundError:
            problems.append(f"{path}: missing; no loss curves from this scene")
        except (OSError, ValueError, KeyError, TypeError) as err:
            problems.append(f"{path}: cannot be read as stage records ({type(err).__name__}: "
                            f"{err}); expected [{{name, seconds, history}}]")
    return out


def average_curves(stage: str, histories: list[dict[str, list]]) -> StageCurves:
    """Mean of each term over the scenes that have it, at every iteration of the longest run.

    Within a job every scene's stage has the same number of steps; a shorter history is a
    stage that stopped at rest (every later step would repeat its last one), so it holds its
    last value. (Cutting every run to the shortest drew a stage that one scene ended at once —
    people apart and in order — as a single point.)"""
    terms: dict[str, np.ndarray] = {}
    for term in sorted({t for h in histories for t in h}):
        runs = [np.asarray(h[term], dtype=float) for h in histories if len(h.get(term, ())) > 0]
        if runs:
            length = max(len(r) for r in runs)
            terms[term] = np.mean([np.pad(r, (0, length - len(r)), mode="edge") for r in runs],
                                  axis=0)
    return StageCurves(stage, terms, sum(bool(h) for h in histories))


FLOOR_DECADES = 6  # the y axis shows at most this many decades below a stage's largest value


def term_colours(terms: list[str]) -> dict[str, tuple[float, float, float, float]]:
    """One distinct colour per term (tab20 then a hue wheel), ``total`` always black."""
    from matplotlib import colormaps

    out: dict[str, tuple[float, float, float, float]] = {}
    others = [t for t in terms if t != "total"]
    table = colormaps["tab20"].colors if len(others) <= 20 else None
    for k, term in enumerate(others):
        if table is not None:
            out[term] = (*table[(2 * k) % 20 if k < 10 else 2 * (k - 10) + 1], 1.0)
        else:
            out[term] = colormaps["hsv"](k / len(others))
    if "total" in terms:
        out["total"] = (0.0, 0.0, 0.0, 1.0)
    return out


def loss_floor(curves: StageCurves) -> float:
    """The y axis' lower end: FLOOR_DECADES decades below the largest drawn value (or the
    smallest positive value when that is higher), so a 1e-16 point does not squash the axis."""
    values = np.concatenate([curves.terms[t] for t in curves.drawable()])
    positive = values[values > 0]
    return max(float(positive.min()), float(positive.max()) * 10.0 ** -FLOOR_DECADES)


def loss_plot(curves: StageCurves, path: Path,
              colours: dict[str, tuple[float, float, float, float]] | None = None) -> int:
    """One stage's terms against iteration on a log y axis clipped at :func:`loss_floor`;
    values <= 0 are not drawn, values below the floor sit on it (open markers). Returns how
    many points were clipped."""
    fig = new_figure((6.4, 3.8))
    ax = fig.subplots()
    drawn = curves.drawable()
    colours = {**term_colours(drawn), **(colours or {})}
    floor = loss_floor(curves) if drawn else 1.0
    clipped = 0
    for term in drawn:
        values = curves.terms[term]
        shown = np.where(values > 0, np.maximum(values, floor), np.nan)
        low = (values > 0) & (values < floor)
        clipped += int(low.sum())
        x = np.arange(len(values))
        ax.plot(x, shown, label=term, color=colours[term],
                linewidth=2.0 if term == "total" else 1.2)
        if low.any():
            ax.plot(x[low], shown[low], linestyle="none", marker="v", mfc="none",
                    color=colours[term])
    ax.set_yscale("log")
    if drawn:
        ax.set_ylim(bottom=floor / 1.5)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss (log)")
    note = f"; {clipped} point(s) below {floor:.1e} drawn on the floor (▽)" if clipped else ""
    ax.set_title(f"stage '{curves.stage}': mean over {curves.n_scenes} scene(s){note}",
                 fontsize=9)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    save_figure(fig, path)
    return clipped


def new_figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 100) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
