"""The losses of the method: pure functions of tensors, one concept per module, PHOSA's
variant of a concept a parameter of it (a normalisation, a target convention).

- ``sdf``: penetration grids phi = -min(SDF, 0) of watertight meshes and their sampling;
- ``collision``: SDF collision between placed meshes (eq. 4-6);
- ``depth_order``: ordinal depth over pairs of instances (PHOSA's sums, or ours' per-pair
  and per-image normalisations);
- ``interaction``: PHOSA's interaction tests (2D boxes + z gap) and its centroid MSE;
- ``silhouette``: the masked L2 and edge chamfer (eq. 12; PHOSA's sums and ratio), off-screen;
- ``phosa``: the same silhouette terms on PHOSA's {1, 0, -1} targets;
- ``priors``: intrinsic scale prior; ``depth_prior``, ``reprojection``: ours' extras;
- ``pairs``: which instance pairs a pairwise loss may penalise.

Every loss returns an exact zero that keeps the graph when it has nothing to sum, and raises
ReconError naming the argument on malformed input. The optimisation stages weight the terms.
"""

from recon.losses.collision import (
    CollisionTerms,
    PlacedGrid,
    boxes_overlap,
    geman_mcclure,
    overlapping_boxes,
    pair_collision,
    penetration,
    scene_collision,
)
from recon.losses.depth_order import PHOSA_IMAGE_SIZE, pairwise_ordinal_depth
from recon.losses.depth_prior import depth_prior
from recon.losses.interaction import (
    box_iou,
    centroid_mse,
    coarse_partners,
    image_box,
    part_pair_interacts,
    person_partners,
    z_gap,
)
from recon.losses.pairs import kind_pair_mask
from recon.losses.phosa import edge_chamfer_sum, keep_ratio_silhouette, masked_sum_silhouette
from recon.losses.priors import scale_prior
from recon.losses.reprojection import reprojection
from recon.losses.sdf import SDFGrid, grid_box, point_mesh_distance, sample_phi, sdf_grid
from recon.losses.silhouette import (
    SilhouetteTerms,
    edge_chamfer,
    edge_distance_transform,
    edge_map,
    occlusion_aware_silhouette,
    offscreen_penalty,
    phosa_target,
    silhouette_l2,
)

__all__ = [
    "PHOSA_IMAGE_SIZE", "CollisionTerms", "PlacedGrid", "SDFGrid", "SilhouetteTerms",
    "box_iou", "boxes_overlap", "centroid_mse", "coarse_partners", "depth_prior",
    "edge_chamfer", "edge_chamfer_sum", "edge_distance_transform", "edge_map",
    "geman_mcclure", "grid_box", "image_box", "keep_ratio_silhouette", "kind_pair_mask",
    "masked_sum_silhouette", "occlusion_aware_silhouette", "offscreen_penalty",
    "overlapping_boxes",
    "pair_collision", "pairwise_ordinal_depth", "part_pair_interacts", "penetration",
    "person_partners", "phosa_target", "point_mesh_distance",
    "reprojection", "sample_phi", "scale_prior", "scene_collision", "sdf_grid",
    "silhouette_l2", "z_gap",
]
