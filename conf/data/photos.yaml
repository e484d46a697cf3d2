# Photographs prepared by recon-prepare: each scene folder under data.root holds image.png,
# camera.json (the photo's focal length), detections.json (COCO results) and
# init/humans.json. recon-run data=photos data.root=PARENT_OF_THE_SCENE_FOLDERS
root: null
detector: coco
detections: detections.json
min_score: null              # null: each scene's --min-score (prepare.json); else a number
assume_default_focal: false  # true: ignore camera.json, f = long image side
