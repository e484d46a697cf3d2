# The full method: human-human stage, occlusion-aware object fitting, joint stage.
name: ours
humans:
  enabled: true
  iterations: 100
  lr: 0.01
  optimise: [rotation, translation, scale]
  weights:
    collision: 1.0
    depth: 1.0
    interaction: 1.0
    scale_prior: 100.0
objects:
  exemplars: 1
  hypotheses: 64
  iterations: 50
  lr: 0.01
  resolution: 256
  inpainting: true
  eta: true
  edge_weight: 0.5
joint:
  enabled: true
  iterations: 200
  lr: 0.005
  optimise_humans: [translation, scale]
  weights:
    h_collision: 1.0
    h_depth: 1.0
    h_interaction: 1.0
    ho_collision: 1.0
    ho_depth: 1.0
    ho_interaction: 20.0
    ho_interaction_fine: 50.0
    occ_sil: 10.0
    scale_prior: 100.0
