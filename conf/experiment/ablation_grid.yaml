# @package _global_
# recon-run -m +experiment=ablation_grid : every ablation (the paper's components and ours'
# extras, conf/ablation: 20 files with `full`) x tau in {0.0, 0.1, 0.3} (20 x 3 = 60 jobs).
defaults:
  - override /method: ours

name: ablation_grid

hydra:
  sweeper:
    params:
      ablation: glob(*)
      occlusion.iou_threshold: 0.0,0.1,0.3
