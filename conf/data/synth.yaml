root: null          # null: the built-in synthetic suite (generated into the cache on first use)
suite: synth-v1
suite_scenes: 12    # built-in suite only: the first 12 scenes (3 per kind) keep the default run
                    # under 10 minutes; null runs all 24
limit: null         # first N scenes, sorted by name
scenes: null        # e.g. [scene_000, scene_003]
detector: colour_key
detections: detections.json
assume_default_focal: false  # true: ignore camera.json, f = long image side
