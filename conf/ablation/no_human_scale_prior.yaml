# @package _global_
# Ours without its extra 'human_scale_prior' (conf/method/ours.yaml says what it does).
ablation: {name: no_human_scale_prior, group: extra}
method:
  extras: {human_scale_prior: {enabled: false}}
