# @package _global_
# Ours without its extra 'collision_ramp' (conf/method/ours.yaml says what it does).
ablation: {name: no_collision_ramp, group: extra}
method:
  extras: {collision_ramp: {enabled: false}}
