# @package _global_
# A quick pass through the whole harness (every stage, tiny iteration counts): checks that a
# set-up works, not results. recon-run +experiment=smoke [data.root=DIR]
name: smoke

data:
  limit: 2

method:
  humans:
    iterations: 3
  objects:
    search:
      hypotheses: 4
      batch: 4
      iterations: 2
  joint:
    iterations: 3

render:
  resolution: 64

tracker:
  log_every: 2
