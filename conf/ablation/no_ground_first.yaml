# @package _global_
# Ours without its extra 'ground_first' (conf/method/ours.yaml says what it does).
ablation: {name: no_ground_first, group: extra}
method:
  extras: {ground_first: {enabled: false}}
