# @package _global_
# The paper's collision terms off (human stage and joint stage).
ablation: {name: no_collision, group: paper}
method:
  humans: {terms: {h_collision: false}}
  joint: {terms: {h_collision: false, ho_collision: false}}
