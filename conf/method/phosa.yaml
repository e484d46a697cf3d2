# PHOSA as released: no human stage, no inpainting, no collision terms, no human-human
# terms; people only change scale.
defaults:
  - ours
  - _self_

name: phosa
humans:
  enabled: false
objects:
  inpainting: false
joint:
  optimise_humans: [scale]
  weights:
    h_collision: 0.0
    h_depth: 0.0
    h_interaction: 0.0
    ho_collision: 0.0
