iou_threshold: 0.3   # tau
max_occluders: 4
inpainter: telea     # telea | ns | biharmonic | exemplar
dilate: 2
radius: 5
