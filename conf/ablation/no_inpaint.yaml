# @package _global_
# No occluder subsets: objects fitted on the detected mask only, with eta and the edge term.
ablation: {name: no_inpaint, group: paper}
method:
  objects: {occluder_subsets: false}
