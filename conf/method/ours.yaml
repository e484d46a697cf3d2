# Ours = the paper's method (paper.yaml) + these extras, each switched here and ablated by its
# own file (ablation=no_<extra>, Table 3's "extras" block):
# - depth_search: before the joint steps, each instance slides along its viewing rays to one
#   of `candidates` depths within exp(+-range) when that at least halves the depth-order terms
#   and lowers the joint loss (gradient steps cannot carry one instance through another);
# - pair_depth: depth order as a sum over pairs of means over each pair's contested pixels
#   (joint stage) and as a mean over the image (human stage), with their own weights, instead
#   of PHOSA's pixel sums;
# - collision_ramp: the collision weights grow geometrically x factor over the joint stage;
# - reprojection: each person's centroid keeps its image position (both stages);
# - human_scale_prior: a scale prior on people in the human stage;
# - depth_prior: in the joint stage, sum_i ((log z_i - log z_i0) / sigma_i)^2, so the instance
#   whose depth is least certain moves to fix an order or a collision: people sigma =
#   people_sigma (a weak-perspective regressor's relative depth error), objects their
#   category's relative size spread (a silhouette fixes size / depth, not either);
# - iou_subset: the occluder subset whose fit has the best soft IoU with its own target wins,
#   not the lowest L_occ-sil (which favours the plain mask: its eta ignores the hidden pixels,
#   so it has less to fit); measured on synth-v2's tuning split (benchmarks/occlusion.py);
# - occluder_order: in the joint stage, an object whose chosen subset removed people slides back
#   along its viewing rays until it lies `margin` m behind them where they overlap (they were
#   in front of it: it was seen through them); chosen on synth-v2's tune-occluded split.
defaults:
  - paper
  - _self_

name: ours
extras:
  depth_search:
    enabled: true
    candidates: 9
    range: 0.4
    people: true
  pair_depth:
    enabled: true
    humans_depth: 300.0
    h_depth: 10.0
    ho_depth: 10.0
  collision_ramp:
    enabled: true
    factor: 20.0
  reprojection:
    enabled: true
    humans: 50.0
    joint: 50.0
  human_scale_prior:
    enabled: true
    weight: 10.0
  depth_prior:
    enabled: true
    weight: 5.0  # measured on a generated suite (recon-synth --seed 5 --count 8)
    # chosen on synth-v2's tuning split: 0.1 / 0.3 / 0.8 gave people's error 0.376 / 0.371 /
    # 0.433 m, per-vertex 0.438 / 0.432 / 0.495 m (benchmarks/method_suite.py --suite .../tune)
    people_sigma: 0.3
  iou_subset:
    enabled: true
  occluder_order:
    enabled: true
    margin: 0.1  # tune-occluded: 0 / 0.1 / 0.2 / 0.3 gave centroid 0.663 / 0.656 / 0.687 / 0.707 m
    quantile: 0.9  # tune-occluded at margin 0.1: 0.5 / 0.9 / 1.0 gave 0.697 / 0.656 / 0.702 m
