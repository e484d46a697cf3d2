# @package _global_
# recon-run -m +experiment=ablation_grid : every ablation (the paper's components and ours'
# extras, conf/ablation: 20 files with `full`) x tau in {0.0, 0.1, 0.3} (20 x 3 = 60 jobs).
# tau is the outer loop: the jobs a parallel launcher runs side by side are different
# ablations at one tau, which share no stage they would compute twice at once; the later taus
# then find every stage tau leaves unchanged (most scenes have no occluder) in the cache.
defaults:
  - override /method: ours

name: ablation_grid

hydra:
  sweeper:
    params:
      occlusion.iou_threshold: 0.0,0.1,0.3
      ablation: glob(*)
