name: no_depth
depth: false
