# @package _global_
# Ours without its extra 'depth_prior' (conf/method/ours.yaml says what it does).
ablation: {name: no_depth_prior, group: extra}
method:
  extras: {depth_prior: {enabled: false}}
