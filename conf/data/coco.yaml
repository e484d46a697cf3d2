# Scenes with detections from a COCO-results file in each scene folder
# (e.g. Mask R-CNN / PointRend output). Set data.root to the folder of scene folders.
root: null
detector: coco
detections: detections.json
assume_default_focal: false  # true: ignore camera.json, f = long image side
