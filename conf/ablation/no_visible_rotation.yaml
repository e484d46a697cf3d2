# @package _global_
# Ours without its extra 'visible_rotation' (conf/method/ours.yaml says what it does): every
# inpainted occluder-subset target gets a pose search of its own, as the paper fits it.
ablation: {name: no_visible_rotation, group: extra}
method:
  extras: {visible_rotation: {enabled: false}}
