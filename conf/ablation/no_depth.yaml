# @package _global_
# The ordinal depth terms off (human stage and joint stage).
ablation: {name: no_depth, group: paper}
method:
  humans: {terms: {h_depth: false}}
  joint: {terms: {depth: false}}
