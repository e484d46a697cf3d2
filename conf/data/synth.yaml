root: null          # null: the built-in synthetic suite (generated into the cache on first use)
suite: synth-v3     # synth-v3 (default: real adult object sizes) | synth-v2 | synth-v1 (earlier
                    # benchmarks, kept for comparison)
split: test         # synth-v3, synth-v2: tune (tune settings here only) | test (published figures) |
                    # tune-occluded (24 occluded scenes, tuning only) |
                    # test-occluded (24 held-out occluded scenes) |
                    # tune-uneven (24 scenes not on one flat ground, tuning only) |
                    # test-uneven (24 held-out scenes not on one flat ground)
suite_scenes: 12    # built-in suite only: the split's first 12 scenes (3 per kind) keep the
                    # default run under 10 minutes from a cold cache; null runs all 24
limit: null         # first N scenes, sorted by name
scenes: null        # e.g. [scene_000, scene_003]
detector: colour_key
detections: detections.json
assume_default_focal: false  # true: ignore camera.json, f = long image side
