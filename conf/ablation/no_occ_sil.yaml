# @package _global_
# Eq. 12 dropped: objects fitted on the detected mask with a plain masked L2 (no occluder
# subsets, no eta, no edge term); the joint silhouette term stays, without eta.
ablation: {name: no_occ_sil, group: paper}
method:
  objects: {occluder_subsets: false, eta: false, search: {edge_weight: 0.0}}
  joint: {eta: false}
