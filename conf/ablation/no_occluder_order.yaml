# @package _global_
# Ours without its extra 'occluder_order' (conf/method/ours.yaml says what it does).
ablation: {name: no_occluder_order, group: extra}
method:
  extras: {occluder_order: {enabled: false}}
