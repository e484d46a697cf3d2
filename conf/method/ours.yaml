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
# - human_scale_prior: a scale prior on people in the human stage.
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
