# PHOSA as released (facebookresearch/phosa 15f864d: phosa/constants.py, phosa/global_opt.py,
# phosa/pose_optimization.py; facts in ../shared notes/phosa-released.md). No human stage, no
# inpainting, no collision term (listed by the release, never computed).
#
# Object pose search (recon.optimize.pose_search): 2000 rotations uniform on SO(3), each with
# the translation that fits its projected box to the mask's box, 50 Adam steps at lr 1e-3 on
# a 6-D rotation and the translation; loss = sum of (keep * S - M)^2 + 0.5 * sum of
# edges(keep * S) * EDT(edges(M))^0.5 + 1000 * off-screen, on a square crop of the box grown
# by 0.3 (render.crop_expansion); keep = the pixels of no other instance (eta); the lowest
# loss wins. One mesh per class (the library's first exemplar), at the category's mean size.
#
# Joint stage (recon.optimize.joint, its loss recon.optimize.joint_loss): 400 Adam steps at
# lr 1e-3 on objects' translation, 6-D rotation, intrinsic scale and people's intrinsic scale
# (about the camera centre); terms x the class's weight:
#   sil          sum over the crop of (keep * S - M)^2 / sum of keep, mean over objects
#   depth        ordinal depth over every ordered pair of instances, people included: a sum
#                over pixels / the number of overlapping pairs (self-pairs counted)
#   inter        per person, the object whose grown box best overlaps its part boxes (IoU
#                sum > 0) within the class's z gap: MSE of the centroids, mean over pairs
#   inter_part   object part <-> body part pairs with overlapping grown boxes within the z
#                gap: MSE of the part centroids, mean over pairs
#   scale        sum over objects of (s - prior mean)^2, s in PHOSA's units (half the size in
#                metres); scale_person sum over people (s - 1)^2
# Box expansions are recon.categories (PHOSA's BBOX_EXPANSION / _PARTS).
#
# Resolutions: the pixel sums are rescaled to PHOSA's per-pixel strength rather than rendered
# at PHOSA's sizes (a 2-core CPU cannot render 2000 hypotheses x 50 steps at 256 px or every
# instance at 640 px for 400 steps within a minute): a sum over a render of long side r counts
# (reference / r)^2 per pixel - depth at render.resolution against 640
# (recon.losses.PHOSA_IMAGE_SIZE), the pose search at 32 px against 256 (edge band and EDT
# measured in 256-px units). The joint silhouette term is a ratio of sums, the same at any
# resolution (64 px here).
#
# Several object classes in one image (the release fits one class per image): each object's
# terms (sil, scale, and pairs with it in depth, inter, inter_part) use its class's row; a
# pair of two objects the mean of their rows; person-only terms (scale_person, person-person
# depth pairs) the image's class row when it has one object class, else the `default` row.
# Classes without a row use `default`. Object scale priors are the library's category means
# (its exemplars are not PHOSA's meshes).
name: phosa
objects:
  exemplars: 1  # PHOSA has one mesh per class
  occluder_subsets: false
  eta: true
  search:
    hypotheses: 2000
    batch: 500
    iterations: 50
    lr: 1.0e-3
    edge_weight: 0.5
    offscreen_weight: 1000.0
    edge_kernel: 7
    edge_power: 0.5
    reference_resolution: 256
    resolution: 32
joint:
  enabled: true
  iterations: 400
  lr: 1.0e-3
  optimise_humans: [scale]
  terms: {h_collision: false, ho_collision: false, h_interaction: false}
  eta: true
  silhouette_resolution: 64
  max_gap: 2.0
  # lw_inter, lw_depth, lw_inter_part, lw_sil, lw_collision (never computed here), lw_scale,
  # lw_scale_person
  weights:
    default:       {inter: 20, depth: 1.0,  inter_part: 50,  sil: 10, collision: 2,   scale: 100,   scale_person: 100}
    bat:           {inter: 30, depth: 0.01, inter_part: 100, sil: 20, collision: 1,   scale: 1.0e4, scale_person: 1.0e3}
    bench:         {inter: 30, depth: 0.1,  inter_part: 50,  sil: 50, collision: 10,  scale: 1.0e3, scale_person: 100}
    bicycle:       {inter: 20, depth: 1.0,  inter_part: 50,  sil: 10, collision: 2,   scale: 100,   scale_person: 100}
    laptop:        {inter: 20, depth: 0.01, inter_part: 20,  sil: 10, collision: 10,  scale: 1.0e3, scale_person: 1.0e3}
    motorcycle:    {inter: 0,  depth: 1.0,  inter_part: 100, sil: 20, collision: 2,   scale: 100,   scale_person: 100}
    surfboard:     {inter: 50, depth: 10,   inter_part: 100, sil: 10, collision: 20,  scale: 1.0e3, scale_person: 1.0e3}
    skateboard:    {inter: 10, depth: 0.01, inter_part: 50,  sil: 10, collision: 100, scale: 1.0e4, scale_person: 1.0e3}
    tennis_racket: {inter: 30, depth: 0.01, inter_part: 500, sil: 10, collision: 10,  scale: 1.0e4, scale_person: 100}
  # INTERACTION_THRESHOLD: z gap (m) below which a person and an object (or parts) interact
  z_threshold: {bat: 5, bench: 3, bicycle: 2, laptop: 2.5, motorcycle: 5, skateboard: 3,
                surfboard: 5, tennis_racket: 5}
  h_z_threshold: 0.0  # PHOSA has no person-person interaction (off in `terms` too)
