# @package _global_
# The interaction terms off: person-object coarse and fine, person-person (and with them
# ours' part-to-part contact term, which replaces the first two: recon.stage_settings).
ablation: {name: no_interaction, group: paper}
method:
  humans: {terms: {h_interaction: false}}
  joint: {terms: {inter: false, inter_part: false, h_interaction: false}}
