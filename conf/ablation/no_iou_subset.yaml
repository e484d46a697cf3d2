# @package _global_
# Ours without its extra 'iou_subset' (conf/method/ours.yaml says what it does).
ablation: {name: no_iou_subset, group: extra}
method:
  extras: {iou_subset: {enabled: false}}
