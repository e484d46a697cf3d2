resolution: 256
far: 100.0
crop_expansion: 0.3
