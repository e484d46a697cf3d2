# @package _global_
# Ours without its extra 'ground_plane' (conf/method/ours.yaml says what it does).
ablation: {name: no_ground_plane, group: extra}
method:
  extras: {ground_plane: {enabled: false}}
