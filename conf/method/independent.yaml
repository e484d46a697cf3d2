# Independent composition: each person and object on its own, no coherence stages.
defaults:
  - ours
  - _self_

name: independent
humans:
  enabled: false
joint:
  enabled: false
