name: no_iou_subset
group: extra
iou_subset: false
