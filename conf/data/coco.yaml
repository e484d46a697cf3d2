# Real photos with COCO-results detections in each scene folder. root: null is the built-in
# suite coco-persons (24 COCO-2017 photos of people with objects, COCO's own masks, prepared
# by recon-prepare into the cache on first use); else data.root is a folder of scene folders
# that recon-prepare wrote (any detector's output, e.g. Mask R-CNN / PointRend).
root: null
suite: coco-persons
detector: coco
detections: detections.json
min_score: null              # null: each scene's --min-score (prepare.json); else a number
suite_scenes: null           # every photo of the suite
limit: null                  # first N scenes, sorted by name
scenes: null                 # e.g. ["000000000531"]
assume_default_focal: false  # true: ignore camera.json, f = long image side
