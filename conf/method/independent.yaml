# Independent composition: each person as the regressor placed it and each object fitted
# alone by the paper's object stage (phosa's pose search on occluder subsets); no coherence
# stages.
defaults:
  - paper
  - _self_

name: independent
humans:
  enabled: false
joint:
  enabled: false
