# @package _global_
# Ours without its extra 'pruned_search' (conf/method/ours.yaml says what it does): PHOSA's
# full pose search, every hypothesis refined.
ablation: {name: no_pruned_search, group: extra}
method:
  extras: {pruned_search: {enabled: false}}
