# @package _global_
# Ours without its extra 'reprojection' (conf/method/ours.yaml says what it does).
ablation: {name: no_reprojection, group: extra}
method:
  extras: {reprojection: {enabled: false}}
