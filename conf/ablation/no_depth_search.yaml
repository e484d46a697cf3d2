# @package _global_
# Ours without its extra 'depth_search' (conf/method/ours.yaml says what it does).
ablation: {name: no_depth_search, group: extra}
method:
  extras: {depth_search: {enabled: false}}
