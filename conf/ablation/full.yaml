# Flags the stages apply (recon.config.ablated_weights, object_fit_options, extra_enabled);
# each other option switches one component off. `group` names the report block it belongs
# to: paper (the paper's components) or extra (what ours adds to the paper).
name: full
group: none
collision: true
depth: true
interaction: true
occ_sil: true
inpaint: true
depth_search: true
pair_depth: true
collision_ramp: true
reprojection: true
human_scale_prior: true
depth_prior: true
