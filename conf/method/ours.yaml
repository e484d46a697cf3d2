# The full method: human-human stage, occlusion-aware object fitting, joint stage.
# Loss normalisations (recon/losses): collision sums penetration (m) over proxy vertices;
# depth order is a mean over the image's pixels in the human stage and, in the joint stage,
# a sum over pairs of means over each pair's contested pixels; silhouettes are means over crop
# pixels.
name: ours
humans:
  enabled: true
  iterations: 60
  lr: 0.01
  optimise: [rotation, translation, scale]
  weights:
    collision: 10.0
    depth: 300.0
    interaction: 0.01
    scale_prior: 10.0
    reprojection: 50.0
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
  lr_rotation: 0.003  # objects' rotation; the silhouette fit already set it
  grip_exclusion: false  # true: HO collision ignores hands and gripped parts of held objects
  depth_normalisation: pair  # depth order: per pair, over its contested pixels
  collision_ramp: 20.0  # collision weights grow x20 over the iterations
  depth_search: 9  # depths tried per instance along its viewing rays before the steps
  depth_search_range: 0.4  # within exp(+-0.4) of where it is
  depth_search_people: true
  weights:
    h_collision: 10.0
    h_depth: 10.0
    h_interaction: 0.01
    ho_collision: 10.0
    ho_depth: 10.0
    ho_interaction: 0.05
    ho_interaction_fine: 0.2
    occ_sil: 10.0
    scale_prior: 0.1
    reprojection: 50.0
