"""The losses of the method: pure functions of tensors, one family per module.

- ``sdf``: penetration grids phi = -min(SDF, 0) of watertight meshes and their sampling;
- ``collision``: SDF collision between placed meshes (eq. 4-6);
- ``depth_order``: ordinal depth between observed and rendered front instances;
- ``interaction``: coarse (centroid) and fine (part) interaction;
- ``silhouette``: occlusion-aware silhouette with the edge (chamfer) term (eq. 12), off-screen;
- ``priors``: intrinsic scale prior;
- ``pairs``: which instance pairs a pairwise loss may penalise;
- ``phosa``: PHOSA's released silhouette, edge and interaction terms.

Every loss returns an exact zero that keeps the graph when it has nothing to sum, and raises
ReconError naming the argument on malformed input. The optimisation stages weight the terms.
"""

from recon.losses.collision import (
    CollisionTerms,
    PlacedGrid,
    boxes_overlap,
    geman_mcclure,
    pair_collision,
    penetration,
    scene_collision,
)
from recon.losses.depth_order import (
    PHOSA_IMAGE_SIZE,
    depth_order_loss,
    pairwise_ordinal_depth,
    rendered_front,
)
from recon.losses.interaction import (
    BoxOverlap2DZGap,
    BoxOverlap3D,
    PartPair,
    centroid_distance,
    coarse_interaction,
    fine_interaction,
)
from recon.losses.pairs import kind_pair_mask
from recon.losses.phosa import (
    centroid_mse,
    coarse_partners,
    edge_chamfer_sum,
    keep_ratio_silhouette,
    masked_sum_silhouette,
    part_pair_interacts,
    z_gap,
)
from recon.losses.priors import scale_prior
from recon.losses.sdf import SDFGrid, grid_box, point_mesh_distance, sample_phi, sdf_grid
from recon.losses.silhouette import (
    SilhouetteTerms,
    edge_distance_transform,
    edge_map,
    occlusion_aware_silhouette,
    offscreen_penalty,
)

__all__ = [
    "PHOSA_IMAGE_SIZE", "centroid_mse", "coarse_partners", "edge_chamfer_sum",
    "keep_ratio_silhouette", "masked_sum_silhouette", "pairwise_ordinal_depth",
    "part_pair_interacts", "z_gap",
    "BoxOverlap2DZGap", "BoxOverlap3D", "CollisionTerms", "PartPair", "PlacedGrid", "SDFGrid",
    "SilhouetteTerms", "boxes_overlap", "centroid_distance", "coarse_interaction",
    "depth_order_loss", "edge_distance_transform", "edge_map", "fine_interaction",
    "geman_mcclure", "grid_box", "kind_pair_mask", "occlusion_aware_silhouette",
    "offscreen_penalty", "pair_collision", "penetration", "point_mesh_distance",
    "rendered_front", "sample_phi", "scale_prior", "scene_collision", "sdf_grid",
]
