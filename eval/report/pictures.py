"""Pictures of scenes for the report: a gallery of the worst scenes per headline metric, each
a PNG with rows = initialisation, final result and ground truth, columns = the overlay on the
input image, a side view and a top view.

The side and top views of all rows share ONE 3D framing, so init, final and ground truth can
be compared by position and size. The framing holds the instances that matter
(``eval.framing``), so one far-off object does not shrink the rest to dots; the instances left
out are named under the picture with their distance. Each view draws the ground plane (a
slab under the lowest human foot), the input camera (a dark pyramid at the origin, opening
along +z) when it is near enough to frame, and a scale bar on the ground (a dark bar of the
length named in the caption, at the framed instances' centre). Meshes are coloured by what they
are — a grey initialisation, one colour per method, a ground-truth colour — at saturation
:data:`SATURATION`, far from the synthetic images' palette (saturation 0.85) and background
(at most 0.2), so a mesh never reads as a part of the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.aggregate import Job, SweepTable
from eval.framing import framed_instances
from eval.report.plots import new_figure, ok_scenes, safe_name, save_figure
from eval.report.tables import HIGHER_IS_BETTER, metric_values
from recon.categories import hsv_to_rgb
from recon.errors import ReconError
from recon.harness.layout import JobLayout
from recon.scene import Scene
from recon.scene_io import read_scene

HEADLINE = ("v2v_err_m", "trans_err_m", "E_HO-depth", "E_H-depth", "E_HO-col", "E_H-col",
            "PCDR")
SATURATION = 0.5
METHOD_HUES = {"ours": 225.0, "paper": 285.0, "phosa": 45.0, "independent": 195.0}
OTHER_HUE = 345.0
GT_HUE = 105.0
INIT_GREY = (160, 160, 160)
CAMERA_RGB = (40, 40, 40)
GROUND_RGB = (205, 200, 190)
SCALE_RGB = (60, 60, 60)
VIEW_TITLES = {"overlay": "overlay on the input image",
               "side": "side view: from the right, camera at LEFT",
               "top": "top view: from above, camera at BOTTOM"}


def method_rgb(method: str | None, shade: int = 0) -> tuple[int, int, int]:
    """The colour of a method's meshes (``shade`` alternates the value between instances)."""
    hue = METHOD_HUES.get(str(method), OTHER_HUE)
    return hsv_to_rgb(hue, SATURATION, 0.8 if shade % 2 == 0 else 0.62)


def gt_rgb(shade: int = 0) -> tuple[int, int, int]:
    return hsv_to_rgb(GT_HUE, SATURATION, 0.8 if shade % 2 == 0 else 0.62)


@dataclass(frozen=True)
class GalleryEntry:
    metric: str
    scene: str
    value: float
    rank: int  # 1 = the worst


def worst_scenes(sweep: SweepTable, job: Job, per_metric: int,
                 metrics: tuple[str, ...] = HEADLINE) -> list[GalleryEntry]:
    """Per headline metric, the ``per_metric`` scenes of ``job`` with the worst value (highest
    error, lowest PCDR) among its ok scenes that have init/ and result/."""
    layout = JobLayout(job.path)
    have = {n for n in ok_scenes(job) if (layout.init(n) / "scene.json").is_file()
            and (layout.result(n) / "scene.json").is_file()}
    out = []
    for metric in metrics:
        values = metric_values(sweep, job.name, metric).dropna()
        values = values[[s in have for s in values.index]]
        if values.empty:
            continue
        order = values.sort_values(ascending=metric in HIGHER_IS_BETTER, kind="stable")
        out += [GalleryEntry(metric, str(s), float(v), k + 1)
                for k, (s, v) in enumerate(order.iloc[:max(0, per_metric)].items())]
    return out


def camera_marker(size: float) -> tuple[np.ndarray, np.ndarray]:
    """A pyramid (5, 3) / (6, 3) with its apex at the camera centre, opening along +z."""
    h = size / 2
    verts = np.array([[0, 0, 0], [-h, -h, size], [h, -h, size], [h, h, size], [-h, h, size]],
                     np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [1, 3, 2], [1, 4, 3]])
    return verts, faces


def ground_slab(points: np.ndarray, floor_y: float, margin: float = 0.4
                ) -> tuple[np.ndarray, np.ndarray]:
    """A thin box under ``floor_y`` (camera y points down) spanning the points' x and z."""
    lo, hi = points.min(0) - margin, points.max(0) + margin
    t = 0.01 * max(float(hi[2] - lo[2]), 1.0)
    xs, ys, zs = (lo[0], hi[0]), (floor_y, floor_y + t), (lo[2], hi[2])
    verts = np.array([[x, y, z] for x in xs for y in ys for z in zs], np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return verts, faces


def _colours(scene: Scene, state: str, method: str | None) -> list[tuple[int, int, int]]:
    if state == "init":
        return [INIT_GREY] * len(scene.instances)
    pick = gt_rgb if state == "gt" else (lambda k: method_rgb(method, k))
    return [pick(k) for k in range(len(scene.instances))]


def left_out(states: dict[str, Scene], framed: dict[str, list[int]]) -> list[str]:
    """'state: kind/category k, D m from the camera' for each instance outside the framing."""
    out = []
    for st, scene in states.items():
        for k, inst in enumerate(scene.instances):
            if k not in framed[st]:
                far = float(np.linalg.norm(np.asarray(inst.vertices).mean(0)))
                what = "person" if inst.kind == "human" else (inst.category or "object")
                out.append(f"{STATE_TITLES.get(st, st)}: {what} {k}, {far:.1f} m from the camera")
    return out


def scale_bar(points: np.ndarray, floor_y: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A bar along x on the ground at the points' centre: (8, 3) vertices, (12, 3) faces and
    its length (1, 2 or 5 times a power of ten, about a fifth of the framed width)."""
    width = float(np.ptp(points[:, [0, 2]], axis=0).max())
    target = max(width / 5.0, 1e-3)
    power = 10.0 ** np.floor(np.log10(target))
    length = float(max(m * power for m in (1.0, 2.0, 5.0) if m * power <= target * 1.0001))
    centre = np.median(points, axis=0)
    t = 0.02 * length
    x0, z0 = centre[0] - length / 2, centre[2]
    xs, ys, zs = (x0, x0 + length), (floor_y - t, floor_y), (z0 - t, z0 + t)
    verts = np.array([[x, y, z] for x in xs for y in ys for z in zs], np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return verts, faces, length


@dataclass(frozen=True)
class SceneViews:
    pictures: dict[str, dict[str, np.ndarray]]  # state -> view -> (size, size, 3)
    scale_m: float  # the scale bar's length
    left_out: list[str]  # instances outside the side and top views' framing
    camera_drawn: bool  # False when the camera is too far from the framed instances


def shared_views(states: dict[str, Scene], method: str | None, size: int) -> SceneViews:
    """Every state's overlay, and side and top views in one framing (see the module doc)."""
    from recon.render.shaded import shade
    from recon.render.views import SIDE, TOP, VIEW_BACKGROUND, fit_view, scene_views

    framed = framed_instances(states)
    meshes = {s: [np.asarray(sc.instances[k].vertices, np.float32) for k in framed[s]]
              for s, sc in states.items()}
    every = [v for vs in meshes.values() for v in vs]
    if not every:
        raise ReconError("no meshes to draw")
    points = np.concatenate(every)
    humans = [np.asarray(sc.instances[k].vertices) for s, sc in states.items()
              for k in framed[s] if sc.instances[k].kind == "human"]
    floor = float(np.concatenate(humans)[:, 1].max()) if humans else float(points[:, 1].max())
    extent = float(np.ptp(points, axis=0).max())
    props_v, props_f, props_rgb = [], [], []
    if float(np.linalg.norm(np.median(points, axis=0))) <= 2.0 * max(extent, 1.0):
        cam_v, cam_f = camera_marker(max(0.15, 0.05 * extent))
        props_v, props_f, props_rgb = [cam_v], [cam_f], [CAMERA_RGB]
    ground_v, ground_f = ground_slab(np.concatenate([points, *props_v]), floor)
    bar_v, bar_f, bar_m = scale_bar(points, floor)
    props_v += [ground_v, bar_v]
    props_f += [ground_f, bar_f]
    props_rgb += [GROUND_RGB, SCALE_RGB]
    out: dict[str, dict[str, np.ndarray]] = {}
    for state, scene in states.items():
        colours = _colours(scene, state, method)
        out[state] = {"overlay": scene_views(scene, size, colours, supersample=2)["overlay"]}
    for view, rotation in (("side", SIDE), ("top", TOP)):
        moved, camera = fit_view([*props_v, *every], rotation, size)
        at = len(props_v)
        for state, scene in states.items():
            mine = moved[at:at + len(meshes[state])]
            at += len(meshes[state])
            colours = _colours(scene, state, method)
            out[state][view] = shade(
                [*moved[:len(props_v)], *mine],
                [*props_f, *[np.asarray(scene.instances[k].faces) for k in framed[state]]],
                camera, [*props_rgb, *[colours[k] for k in framed[state]]], supersample=2,
                background_colour=VIEW_BACKGROUND)
    return SceneViews(out, bar_m, left_out(states, framed), bool(props_rgb[0] == CAMERA_RGB))


def read_states(job: Job, scene: str) -> dict[str, Scene]:
    """init, result and (when the job's data root has it) the ground truth of ``scene``."""
    layout = JobLayout(job.path)
    states = {"init": read_scene(layout.init(scene)), "result": read_scene(layout.result(scene))}
    gt = job.data_root / scene / "gt" if job.data_root is not None else None
    if gt is not None and (gt / "scene.json").is_file():
        truth = read_scene(gt)
        if truth.image is None:
            truth = Scene(truth.camera, truth.instances, image=states["result"].image,
                          meta=truth.meta)
        states["gt"] = truth
    return states


STATE_TITLES = {"init": "initialisation", "result": "final", "gt": "ground truth"}


def scene_picture(job: Job, scene: str, path: Path, size: int = 384, title: str = "") -> None:
    """Render ``scene``'s init, result and ground truth of ``job`` into ``path``.
    Raises :class:`ReconError` when a scene folder cannot be read."""
    states = read_states(job, scene)
    drawn = shared_views(states, job.method, size)
    views = drawn.pictures
    cols = ("overlay", "side", "top")
    fig = new_figure((4.0 * len(cols), 3.7 * len(states) + 0.5 * bool(drawn.left_out)))
    axes = fig.subplots(len(states), len(cols), squeeze=False)
    for row, state in enumerate(states):
        for col, view in enumerate(cols):
            ax = axes[row][col]
            ax.imshow(views[state][view])
            ax.set_title(f"{STATE_TITLES[state]}: {VIEW_TITLES[view]}", fontsize=8)
            ax.axis("off")
    r = method_rgb(job.method)
    legend = f"grey = initialisation, RGB{r} = {job.method}"
    if "gt" in states:
        legend += f", RGB{gt_rgb()} = ground truth"
    props = ("dark pyramid = camera, " if drawn.camera_drawn else "") + "slab = ground, "
    fig.suptitle(f"{scene} ({job.label}){' — ' + title if title else ''}\n{legend}; {props}"
                 f"dark bar = {_metres(drawn.scale_m)}", fontsize=9)
    if drawn.left_out:
        import textwrap

        named = "outside the side and top views: " + "; ".join(drawn.left_out[:8]) + (
            f"; and {len(drawn.left_out) - 8} more" if len(drawn.left_out) > 8 else "")
        fig.text(0.5, 0.005, "\n".join(textwrap.wrap(named, 170)), ha="center", va="bottom",
                 fontsize=7)
    fig.tight_layout(rect=(0, 0.06 if drawn.left_out else 0, 1, 1))
    save_figure(fig, path)


def _metres(value: float) -> str:
    return f"{value:g} m" if value >= 1 else f"{value * 100:g} cm"


def render_gallery(job: Job, entries: list[GalleryEntry], folder: Path, size: int,
                   problems: list[str]) -> dict[str, Path]:
    """scene -> PNG under ``folder`` (one per scene, however many metrics list it)."""
    done: dict[str, Path] = {}
    for entry in entries:
        if entry.scene in done:
            continue
        path = folder / f"scene_{safe_name(entry.scene)}.png"
        try:
            scene_picture(job, entry.scene, path, size)
        except ReconError as err:
            problems.append(f"picture of scene {entry.scene} of job {job.name} left out: {err}")
            continue
        done[entry.scene] = path
    return done
