# @package _global_
# Ours without its extra 'subset_bound' (conf/method/ours.yaml says what it does): every
# occluder the boxes name.
ablation: {name: no_subset_bound, group: extra}
method:
  extras: {subset_bound: {enabled: false}}
