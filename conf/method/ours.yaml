# The full method: human-human stage, occlusion-aware object fitting, joint stage.
# Loss normalisations (recon/losses): collision sums penetration (m) over proxy vertices;
# depth order is a mean over the image's pixels; silhouettes are means over crop pixels.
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
  grip_exclusion: false  # true: HO collision ignores hands and gripped parts of held objects
  weights:
    h_collision: 10.0
    h_depth: 300.0
    h_interaction: 0.01
    ho_collision: 10.0
    ho_depth: 300.0
    ho_interaction: 0.05
    ho_interaction_fine: 0.2
    occ_sil: 10.0
    scale_prior: 0.1
    reprojection: 50.0
