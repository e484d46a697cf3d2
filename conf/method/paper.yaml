# The seed paper's method as published (recon/losses, DESIGN.md section 1):
#   stage 1  L_HHI = w_c L_H-collision + w_d L_H-depth + w_i L_H-interaction over each person's
#            R, t, s (pose and shape fixed);
#   stage 2  object 6-DoF from exemplars on occluder subsets with inpainting and L_occ-sil
#            (masked L2 with eta + chamfer on mask edges, eq. 12);
#   stage 3  L_joint = L_HOI + L_HHI over people's t, s and objects' R, t, s,
#            L_HOI = collision + depth + interaction (coarse + fine) + L_occ-sil (no chamfer).
# Inherited from PHOSA: the ordinal depth loss in PHOSA's form (a sum over pixels at a 640 px
# image, over every overlapping pair, divided by the number of such pairs; recon.losses.
# pairwise_ordinal_depth), its depth clamp 2, the intrinsic-scale prior on objects and people,
# interaction partners by box overlap with PHOSA's per-class expansions.
# Nothing else: no depth search, no per-pair depth normalisation, no collision ramp, no
# reprojection anchor, no scale prior in the human stage, no depth prior (see `extras`, all
# off).
#
# Choices the paper leaves open, with the values used here:
# - loss weights (the paper gives none): depth terms 1 (PHOSA's default row), collision 10,
#   H-interaction 0.01, HO-interaction 0.05 coarse / 0.2 fine, occ-sil 10, scale prior 0.1
#   (on ((s - mean) / std)^2: people std 0.1, objects their category's prior std);
# - iterations and step sizes: human stage 60 at lr 0.01, joint stage 150 at lr 0.01 (people)
#   and 0.003 rad (object rotation); object fit: 32 rotation hypotheses per exemplar (upright
#   yaws, on end, random), 30 coarse steps at 64 px, best 3 refined 40 steps at 128 px;
# - exemplars per category 2; the edge (chamfer) weight 0.5 and EDT^0.5 as PHOSA;
# - collision: SDF penetration summed over the other mesh's proxy vertices (Jiang et al.);
# - the interaction test: 3D boxes grown by PHOSA's per-class expansion (coarse), 0.5 (fine).
name: paper
humans:
  enabled: true
  iterations: 60
  lr: 0.01
  optimise: [rotation, translation, scale]
  weights:
    collision: 10.0
    depth: 1.0
    interaction: 0.01
objects:
  exemplars: 2
  hypotheses: 32
  iterations: 40
  lr: 0.05
  resolution: 128
  inpainting: true
  eta: true
  edge_weight: 0.5
joint:
  enabled: true
  iterations: 150
  lr: 0.01
  optimise_humans: [translation, scale]
  lr_rotation: 0.003
  grip_exclusion: false
  weights:
    h_collision: 10.0
    h_depth: 1.0
    h_interaction: 0.01
    ho_collision: 10.0
    ho_depth: 1.0
    ho_interaction: 0.05
    ho_interaction_fine: 0.2
    occ_sil: 10.0
    scale_prior: 0.1
extras:
  depth_search: {enabled: false}
  pair_depth: {enabled: false}
  collision_ramp: {enabled: false}
  reprojection: {enabled: false}
  human_scale_prior: {enabled: false}
  depth_prior: {enabled: false}
  iou_subset: {enabled: false}
  occluder_order: {enabled: false}
