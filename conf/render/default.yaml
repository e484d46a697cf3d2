resolution: 160
far: 100.0
crop_expansion: 0.3
