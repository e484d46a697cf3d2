resolution: 160
crop_expansion: 0.3
