# The seed paper's method: PHOSA as released (phosa.yaml, every value there kept) plus the
# paper's additions, on the same code path (DESIGN.md section 1):
#   stage 1  L_HHI = L_H-collision + L_H-depth + L_H-interaction over each person's R, t, s
#            (pose and shape fixed);
#   stage 2  each object's pose and exemplar from its mask by PHOSA's pose search, on every
#            inpainted occluder subset too, the lowest L_occ-sil winning (eq. 12: PHOSA's
#            masked L2 with the no-occlusion indicator eta, plus its edge chamfer);
#   stage 3  L_joint = L_HOI + L_HHI: PHOSA's joint loss with L_occ-sil (no chamfer) as its
#            silhouette term, plus the collision and person-person terms; people's t and s.
# Rule: where the paper says something, the paper; where it is silent, PHOSA's release.
#
# | value | here | source |
# |---|---|---|
# | human stage on, R t s optimised | enabled, [rotation, translation, scale] | paper sec. 3.2 |
# | human stage terms | h_collision, h_depth, h_interaction | paper eq. L_HHI |
# | human stage schedule | 400 Adam steps at lr 1e-3 | PHOSA global_opt.py (joint stage's; the paper gives none) |
# | human stage weights | the person row of the class table (collision, depth, inter) | PHOSA constants.py (DEFAULT_LOSS_WEIGHTS) |
# | collision form | SDF penetration summed over the other mesh's proxy vertices | PHOSA paper (Jiang et al.'s loss); the release lists lw_collision, never computes it |
# | depth form | PHOSA's ordinal depth: pixel sums / overlapping pairs, clamp 2 | PHOSA global_opt.py |
# | person-person interaction | PHOSA's coarse form: box overlap + z gap, centroid MSE | ours: the paper names the term, gives no form; PHOSA's form for person pairs |
# | person-person z gap | 0.5 m | ours: a body's depth (~0.3 m) plus the regressor's depth noise at 5 m (~6 %) |
# | exemplars per category | 2 (the library's) | paper sec. 3.3 (exemplar chosen with the pose) |
# | occluder subsets + inpainting | on; tau, max subsets, inpainter: the occlusion group | paper sec. 3.3 |
# | subset rule | lowest L_occ-sil | paper sec. 3.3 |
# | eta in the fit and the joint term | on | paper eq. 12 (equal to PHOSA's keep = target >= 0 on the plain mask) |
# | edge (chamfer) term in the fit | 0.5 x EDT^0.5, 7x7 band | paper eq. 12 (a chamfer); weights PHOSA pose_optimization.py |
# | pose search | 2000 uniform rotations, per-rotation box fit, 50 steps at 1e-3, off-screen x 1000 | PHOSA pose_optimization.py (the paper gives none) |
# | joint terms | sil (L_occ-sil, no chamfer), depth, inter, inter_part, scale, scale_person + h/ho collision, h_interaction | paper eq. L_joint; PHOSA global_opt.py |
# | joint weights | PHOSA's class table; ho_collision the object's lw_collision, h_collision the person row's | PHOSA constants.py |
# | joint parameters | people t, s; objects R, t, s | paper sec. 3.4 |
# | joint schedule | 400 Adam steps at lr 1e-3 | PHOSA global_opt.py |
# | silhouette crop | 64 px, ratio to the kept pixels | PHOSA global_opt.py (ratio); 64 px: phosa.yaml |
# | scale priors | (s - mean)^2 in PHOSA's units, class weights; means from the library | PHOSA global_opt.py; means: recon.objects.library |
# | interaction test | 2D part boxes grown by the class expansion + z gap below the class threshold | PHOSA global_opt.py, constants.py |
# | several classes in one image | each object its class row, person terms the image's class or default | ours: the release fits one class per image (phosa.yaml) |
defaults:
  - phosa
  - _self_

name: paper
humans:
  enabled: true
  iterations: 400
  lr: 1.0e-3
  optimise: [rotation, translation, scale]
objects:
  exemplars: 2
  occluder_subsets: true
joint:
  optimise_humans: [translation, scale]
  terms: {h_collision: true, ho_collision: true, h_interaction: true}
  h_z_threshold: 0.5
