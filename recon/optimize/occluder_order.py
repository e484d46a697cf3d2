"""Ours' occluder order (extra ``occluder_order``): an object whose chosen occluder subset
removed people was seen through them, so it lies behind them where they overlap; before the
joint stage (and its depth search), such an object slides back along its viewing rays (its
projection unchanged) until it does. With ``forward`` an object found far behind them comes
forward the same way, to the same place: just behind them (seen through a person, an object
is most often held, ridden or leant on by them), as far as its size prior allows."""

from __future__ import annotations

import math

import torch

from recon.optimize.common import resample_mask
from recon.optimize.state import ObjectFit, Person
from recon.render import render_meshes
from recon.scene import Camera

MAX_OCCLUDER_PUSH = 2.0  # an object moves at most this factor farther to get behind its occluders


def push_behind_occluders(people: list[Person], objects: list[ObjectFit], camera: Camera,
                           cam: Camera, margin: float, quantile: float, forward: bool = False,
                           size_gate: float = 2.0) -> dict[str, float]:
    """Slide each object whose chosen occluder subset removed people (``ObjectFit.occluders``)
    back along its viewing rays — translation and scale times k, which leaves its projection
    unchanged and scales its depth at every pixel by k — until it lies behind them.

    The removed people were in front of the object where they overlap it: on the pixels where
    a removed person is detected (visible mask), rendered, and the object renders too, the
    object's nearest surface should be at least ``margin`` metres behind the person's. k is
    the ``quantile`` over those pixels of (z_person + margin) / z_object (a quantile, not the
    maximum, so a few pixels of a limb's silhouette edge do not decide), at most
    MAX_OCCLUDER_PUSH; an object already behind (k <= 1) stays — unless ``forward``: then
    it comes forward to the same k (so that it lies just behind them), by at most
    1 / MAX_OCCLUDER_PUSH and no farther than leaves its intrinsic scale ``size_gate`` size
    spreads below its category's mean (``ObjectFit.scale_mean`` / ``scale_std``); the
    subset never puts an object in front of anyone. ``camera``: the image's; ``cam``: the one
    rendered at. Returns k per object moved."""
    by_id = {p.id: p for p in people}
    moved: dict[str, float] = {}
    with torch.no_grad():
        for o in objects:
            front = [by_id[i] for i in o.occluders if i in by_id and by_id[i].mask is not None]
            if not front:
                continue
            out = render_meshes([o.world()] + [p.world("full") for p in front],
                                [o.faces] + [p.faces for p in front], cam,
                                with_silhouette=False)
            ratios = []
            for n, p in enumerate(front, start=1):
                seen = torch.as_tensor(resample_mask(p.mask, cam, camera),
                                       device=out.depth.device)
                both = seen & out.coverage[0] & out.coverage[n]
                if both.any():
                    ratios.append((out.depth[n][both] + margin) / out.depth[0][both])
            if not ratios:
                continue
            k = float(torch.quantile(torch.cat(ratios), quantile))
            if k < 1.0 and forward:
                s = float(o.pose.log_s.exp())
                k = max(k, 1.0 / MAX_OCCLUDER_PUSH,
                        (o.scale_mean - size_gate * o.scale_std) / s)
                if k >= 1.0:  # its size allows no nearer place
                    continue
            elif k <= 1.0:
                continue
            k = min(k, MAX_OCCLUDER_PUSH)
            o.pose.uvl = o.pose.uvl + torch.tensor([0.0, 0.0, math.log(k)],
                                                   dtype=o.pose.uvl.dtype,
                                                   device=o.pose.uvl.device)
            o.pose.log_s = o.pose.log_s + math.log(k)
            moved[o.id] = k
    return moved
