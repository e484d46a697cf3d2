"""PHOSA's silhouette and edge terms in the released form: ``recon.losses.silhouette``'s
functions with PHOSA's target convention and pixel sums.

Targets follow PHOSA's convention: T = 1 on the object, 0 on background, -1 on pixels of
other instances (ignored: keep = [T >= 0], M = [T > 0]). With soft silhouettes S:

    sil (joint stage)     sum_p (keep * S - M)^2 / sum_p keep                  (a ratio)
    mask (pose search)    sum_p (keep * S - M)^2 * a                           (a sum)
    edge (pose search)    sum_p E(keep * S)(p) * DT_M(p) * a,  E(X) = maxpool_k(X) - X

``a`` is the area one rendered pixel stands for at PHOSA's crop size ((256 / r)^2 for an
r-pixel render), DT_M the distance to M's edge band, raised to a power, as
``recon.losses.edge_distance_transform`` gives it.

PHOSA's interaction test and loss live in ``recon.losses.interaction`` (re-exported here).
"""

from __future__ import annotations

from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape
from recon.losses.interaction import (  # noqa: F401 - PHOSA's interaction test, one home
    box_iou,
    boxes_touch,
    centroid_mse,
    coarse_partners,
    image_box,
    part_pair_interacts,
    z_gap,
)
from recon.losses.silhouette import edge_chamfer, phosa_target, silhouette_l2


def _split(target: Tensor, like: Tensor) -> tuple[Tensor, Tensor]:
    check_shape("target", target, tuple(like.shape))
    return phosa_target(target.to(like.dtype))


def keep_ratio_silhouette(silhouette: Tensor, target: Tensor) -> Tensor:
    """(B,) sum (keep * S - M)^2 / sum keep; silhouette: (B, H, W), target: (B, H, W) in
    {-1, 0, 1}: ``silhouette_l2`` with PHOSA's target and normalise="keep"."""
    check_shape("silhouette", silhouette, (None, None, None))
    ref, keep = _split(target, silhouette)
    return silhouette_l2(silhouette, ref, keep, normalise="keep")


def masked_sum_silhouette(silhouette: Tensor, target: Tensor, pixel_area: float = 1.0
                          ) -> Tensor:
    """(B,) sum (keep * S - M)^2 * pixel_area: ``silhouette_l2`` with normalise="sum"."""
    check_shape("silhouette", silhouette, (None, None, None))
    ref, keep = _split(target, silhouette)
    return silhouette_l2(silhouette, ref, keep, normalise="sum", pixel_area=pixel_area)


def edge_chamfer_sum(silhouette: Tensor, target: Tensor, edge_dt: Tensor, kernel: int = 7,
                     pixel_area: float = 1.0) -> Tensor:
    """(B,) sum E(keep * S) * DT_M * pixel_area: ``edge_chamfer`` with normalise="sum"."""
    check_shape("silhouette", silhouette, (None, None, None))
    if kernel < 3 or kernel % 2 == 0:
        raise input_error(None, "kernel", kernel, "an odd int >= 3")
    _, keep = _split(target, silhouette)
    return edge_chamfer(silhouette, edge_dt, keep, kernel, normalise="sum",
                        pixel_area=pixel_area)
