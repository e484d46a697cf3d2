# @package _global_
# Ours without its extra 'near_person' (conf/method/ours.yaml says what it does).
ablation: {name: no_near_person, group: extra}
method:
  extras: {near_person: {enabled: false}}
