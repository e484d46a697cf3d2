# @package _global_
# recon-run -m +experiment=table1 : the four methods on the same scenes (4 jobs).
defaults:
  - override /ablation: full

name: table1

hydra:
  sweeper:
    params:
      method: independent,phosa,paper,ours
