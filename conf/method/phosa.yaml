# PHOSA as released: no human stage, no inpainting, no collision terms, no human-human
# terms; people only change scale; the depth-order loss summed over pixels (image-normalised),
# no depth search.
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
  lr_rotation: 0.01
  depth_normalisation: image
  collision_ramp: 1.0
  depth_search: 0
  weights:
    h_collision: 0.0
    h_depth: 0.0
    h_interaction: 0.0
    ho_collision: 0.0
    ho_depth: 300.0  # image-normalised
