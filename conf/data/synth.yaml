root: null          # null: the built-in synthetic suite (generated into the cache on first use)
suite: synth-v1
limit: null         # first N scenes, sorted by name
scenes: null        # e.g. [scene_000, scene_003]
detector: colour_key
detections: detections.json
