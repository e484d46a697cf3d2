# Independent composition: each person and object on its own, no coherence stages (the
# paper's object fit, people as the regressor placed them).
defaults:
  - paper
  - _self_

name: independent
humans:
  enabled: false
joint:
  enabled: false
