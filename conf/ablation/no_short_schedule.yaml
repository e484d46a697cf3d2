# @package _global_
# Ours without its extra 'short_schedule': PHOSA's 400 Adam steps at lr 1e-3 in the human and
# joint stages.
ablation: {name: no_short_schedule, group: extra}
method:
  extras: {short_schedule: {enabled: false}}
