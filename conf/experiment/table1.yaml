# @package _global_
# recon-run -m +experiment=table1 : the three methods on the same scenes (3 jobs).
defaults:
  - override /ablation: full

name: table1

hydra:
  sweeper:
    params:
      method: ours,phosa,independent
