# @package _global_
# Ours without its extra 'pair_depth' (conf/method/ours.yaml says what it does).
ablation: {name: no_pair_depth, group: extra}
method:
  extras: {pair_depth: {enabled: false}}
