# tau: an instance whose box has IoU > tau with an object's box is one of its occluders. The
# paper's equation compares boxes (box IoU, not mask overlap) and its value is 0.3; thin
# objects behind upright people have box IoU 0.05-0.4, so few pass it. 0.0 (any overlap) is
# the value measured best on synth-v2's tuning split (benchmarks/occlusion.py, README).
iou_threshold: 0.0
max_occluders: 4
inpainter: telea     # telea | ns | biharmonic | exemplar
dilate: 2
radius: 5
