# Ours = the paper's method (paper.yaml, on PHOSA's release) + these extras, each switched
# here and ablated by its own file (ablation=no_<extra>, Table 3's "extras" block); each lives
# in a module named for it:
# - depth_search (recon.optimize.depth_search): before the joint steps, each instance slides
#   along its viewing rays to one of `candidates` depths within exp(+-range) when that at
#   least halves the depth term and lowers the joint loss (gradient steps cannot carry one
#   instance through another);
# - pair_depth (recon.losses.depth_order, reduction "pair" / "image"): depth order as a sum
#   over pairs of each pair's pixel sum over its contested pixels (joint stage) and as a mean
#   over the image (human stage), with its own weights instead of PHOSA's class rows;
# - collision_ramp (recon.optimize.collision_ramp): the collision terms grow geometrically x
#   factor over the joint stage;
# - reprojection (recon.losses.reprojection): each person's centroid keeps its image position
#   (both stages);
# - human_scale_prior: a scale prior on people in the human stage;
# - depth_prior (off; recon.losses.depth_prior): in the joint stage, sum_i ((log z_i - log z_i0) /
#   sigma_i)^2: people sigma = people_sigma, objects their category's relative size spread;
# - pruned_search (recon.optimize.pruned_search): the object pose search scores each of
#   PHOSA's `hypotheses` starting rotations with one forward render and refines only the
#   `survivors` best of each exemplar by PHOSA's `iterations` steps (the same fit as the full
#   search whenever its winner starts among them);
# - subset_bound (recon.perception.occluders): an occluder the boxes name counts only if its
#   mask comes within `reach` px of the object's visible mask (one whose mask is far cannot
#   hide any of it): fewer occluder subsets to inpaint, re-detect and search;
# - visible_rotation (recon.optimize.visible_rotation): PHOSA's pose search runs on the
#   detected mask only; each inpainted occluder-subset target refines that fit (its rotation
#   from the visible pixels) for `iterations` steps instead of searching SO(3) again;
# - iou_subset (recon.optimize.subset_rule): the occluder subset whose fit has the best soft
#   IoU with its own target wins, not the lowest L_occ-sil (benchmarks/occlusion.py);
# - occluder_order (recon.optimize.occluder_order): an object whose chosen subset removed
#   people slides back along its viewing rays until it lies `margin` m behind them;
# - ground_plane (recon.extras.ground_plane, ground_support): a support plane fitted robustly
#   to standing people's soles and resting objects' wheels / legs; whoever the evidence puts
#   on it (pose, soles seen, no object under them, the residual inside `gate` sigmas) slides
#   along its viewing rays onto it, weighted by its depth uncertainty; a term keeps it there;
# - joint_humans (off; recon.stage_settings): the paper's human stage is skipped, people
#   placed by the joint stage alone;
# - ground_first (recon.pipeline_parts.ground_first): before the human stage, the
#   ground plane fitted to the regressed soles of the people seen standing, each of them slid
#   along its viewing rays onto it by its share of the residual;
# - person_evidence (recon.stage_settings): people tied to each other by evidence only
#   (collision, depth order, the ground): the paper's centroid pull h_interaction is dropped;
# - proxy_depth (off; recon.optimize.joint_loss): the depth-order term renders people's
#   collision proxies instead of their full meshes (a faster render, the same bodies);
# - short_schedule (off; recon.stage_settings): the human and joint stages take half PHOSA's
#   Adam steps at twice its rate (the same path length in half the steps);
# - contact_evidence (recon.extras.contact_evidence): person-object part contacts decided once
#   from 2D part boxes, masks and the occluder subsets; a pseudo-Huber part-to-part loss on
#   them replaces PHOSA's centroid terms (inter, inter_part);
# - along_rays (recon.stage_settings): people move only along their viewing rays in the human
#   and joint stages (their image position is evidence), not sideways (off);
# - occluders_hold (recon.optimize.joint): a person an object is seen through holds its place
#   in the joint stage; the object moves (off);
# - subset_energy (recon.optimize.subset_energy): between the human and joint stages each
#   object's occluder subset is chosen by the scene's joint energy among the object stage's
#   `keep` best fits and the plain one, each silhouette scored on the detected mask with the
#   plain eta (off).
# The values below were chosen on the earlier re-implementation of the paper (synth-v1 and
# synth-v2's tuning splits, figures in the comments); on the paper built on PHOSA's release
# they are kept as they were, not re-tuned.
# The 32-hypothesis, two-exemplar object fit ours used before is gone: PHOSA's 2000-rotation
# search placed objects better (README: 0.81 m against 1.13-1.25 m on synth-v2's test split).
defaults:
  - paper
  - _self_

name: ours
extras:
  depth_search:
    enabled: true
    candidates: 9
    range: 0.4
    people: true
  pair_depth:
    enabled: true
    humans_depth: 300.0
    h_depth: 10.0
    # synth-v3 tune + tune-occluded, 48 scenes (method.extras.pair_depth.ho_depth=3 / 30):
    # people 0.301 / 0.249 m (mean / median) -> 0.307 / 0.256 / 0.323 / 0.280, objects 0.334
    # / 0.314 -> 0.397 / 0.348 / 0.374 / 0.320: 10 is the best of the three
    ho_depth: 10.0
  collision_ramp:
    enabled: true
    factor: 20.0
  reprojection:
    enabled: true
    humans: 50.0
    # synth-v3 tune + tune-occluded, 48 scenes (method.extras.reprojection.joint=1000,10000):
    # people 0.301 / 0.249 m (mean / median) -> 0.302 / 0.248 and 0.307 / 0.257, objects 0.334
    # / 0.314 -> 0.337 / 0.302 and 0.334 / 0.297, E_H-depth 2.3 -> 24.9 and 36.5 %: kept at 50
    joint: 50.0
  human_scale_prior:
    enabled: true
    weight: 10.0
  depth_prior:
    # off: synth-v3 tune, 12 scenes (recon-run -m method=ours data.split=tune
    # ablation=full,no_depth_prior, then people_sigma / object_fit_sigma overrides): with it
    # people 0.318 / 0.315 m (mean / median), objects 0.625 / 0.420 m, people catastrophes
    # 5/32; without it 0.296 / 0.294, 0.504 / 0.373 (8 of 9 object scenes better), 3/32;
    # with the uncertainties of the evidence (people_sigma 0.06, object_fit_sigma 0.1)
    # 0.334 / 0.310, 0.575 / 0.221, 7/32. Try it with method.extras.depth_prior.enabled=true
    enabled: false
    weight: 5.0  # measured on a generated suite (recon-synth --seed 5 --count 8)
    # chosen on synth-v2's tuning split: 0.1 / 0.3 / 0.8 gave people's error 0.376 / 0.371 /
    # 0.433 m, per-vertex 0.438 / 0.432 / 0.495 m (benchmarks/method_suite.py --suite .../tune)
    people_sigma: 0.3
    object_fit_sigma: 0.0  # added in quadrature to each object's relative size spread
  pruned_search:
    enabled: true
    hypotheses: 2000  # PHOSA's draw, each scored once
    # synth-v3 tune, 8 scenes / 9 objects, object stage alone (benchmarks/pruned_search.py):
    # survivors 8 / 16 / 32 / 64 gave the full search's fit for 67 / 89 / 89 / 89 % of the
    # objects, centroid mean 0.479 / 0.474 / 0.339 / 0.339 m (full 0.311), catastrophes 1 / 1
    # / 0 / 0, 3.1 / 3.0 / 3.6 / 5.0 CPU s per scene (full 88.8)
    survivors: 32
    iterations: 50  # PHOSA's steps
  subset_bound:
    enabled: true
    # 1 + occlusion.dilate: on synth-v3's tune / tune-occluded splits every instance that hides
    # part of an object has its mask within 1 px of the object's visible mask (61 of 61,
    # benchmarks/subset_bound.py); the detector's masks on photos are inexact by about the
    # inpainting hole's dilation (2 px). On the 24 COCO photos it cuts 13 of the 57
    # box-named occluders.
    reach: 3.0
  iou_subset:
    enabled: true
    # between the exemplars fitted to one target; loss (the paper's L_occ-sil) on synth-v3
    # tune-occluded, 24 scenes, object stage alone: centroid 0.956 / 0.487 -> 1.044 / 0.655 m
    # (mean / median; better in 3 scenes, worse in 6)
    exemplar_rule: iou
  visible_rotation:
    # synth-v3 tune-occluded, 24 scenes, object stage alone (benchmarks/occlusion.py): against
    # the paper's search per subset, objects' centroid median 0.487 vs 0.896 m (mean 0.956 vs
    # 1.348), better in 17 / worse in 6 scenes, PCDR_HO 93.1 vs 73.6 %, no flip, 165 vs 218 s
    # for the split; held out the verdict is mixed, against no_inpaint too (docs/results.md)
    enabled: true
    iterations: 50  # PHOSA's steps per hypothesis
  occluder_order:
    enabled: true
    margin: 0.1  # tune-occluded: 0 / 0.1 / 0.2 / 0.3 gave centroid 0.663 / 0.656 / 0.687 / 0.707 m
    quantile: 0.9  # tune-occluded at margin 0.1: 0.5 / 0.9 / 1.0 gave 0.697 / 0.656 / 0.702 m
    # an object found far behind the people it was seen through comes forward to just behind
    # them, its intrinsic scale kept above its category's mean minus size_gate spreads. Off:
    # the two tuning splits disagree (method.extras.occluder_order.forward=true): tune, 24
    # scenes, objects 0.420 / 0.348 -> 0.336 / 0.280 m (better in 6 scenes, worse in 0);
    # tune-occluded, 24, 0.871 / 0.557 -> 0.846 / 0.552 (better 5, worse 8: a bench behind its
    # sitter, a bicycle behind its rider are not "just behind" them; docs/results.md)
    forward: false
    size_gate: 2.0
  near_person:
    # an object fitted far behind a person whose mask overlaps its box also tries that
    # person's depth (offsets m behind them) at its own size; the lower joint loss wins.
    # synth-v3 tune + tune-occluded, 48 scenes (method.extras.near_person.min_move=0,0.2):
    # objects 0.677 / 0.377 m (mean / median) -> 0.349 / 0.330 and 0.334 / 0.314 (better in
    # 13 / 10 scenes, worse in 8 / 1), object catastrophes 8 -> 0 of 45. Held out (test,
    # test-occluded, seed 61: 72 scenes, the rule written before): objects 0.604 / 0.320 ->
    # 0.501 / 0.293 (better 9, worse 3), people 0.341 / 0.292 -> 0.327 / 0.276, object
    # catastrophes 10 -> 6 of 66; but PCDR 74.3 -> 70.2 % and E_HO-col 12.5 -> 17.5 %
    # (docs/results.md)
    enabled: true
    offsets: [0.0, 0.25, 0.5, 0.75]
    min_gap: 0.15
    # 2 sigma of a fitted object's depth error (0.1 on tune): a nearer move is within it
    min_move: 0.2
    # off: tune objects 0.316 / 0.288 -> 0.362 / 0.330 m, tune-occluded 0.347 / 0.315 ->
    # 0.391 / 0.330, PCDR not higher (docs/results.md)
    keep_order: false
  ground_plane:
    # off: on 8 scenes of synth-v3's tuning split it lowered PCDR 80.8 -> 68.3 % and raised the
    # people's median error 0.356 -> 0.375 m at 2.3x the time (its settings untuned); try it
    # with method.extras.ground_plane.enabled=true
    enabled: false
    people_sigma: 0.06  # the regressor's depth error (synth-v2's calibration: ~6 %)
    object_sigma: 0.2  # a silhouette-fitted object's: its category's real size spread
    gate: 3.0
    objects: true
    weight: 1.0
  joint_humans:
    # off until measured held out; synth-v3 tune, 12 scenes (recon-run -m method=ours
    # data.split=tune method.extras.joint_humans.enabled=false,true): people 0.296 / 0.294 m
    # (mean / median) with the paper's human stage, 0.276 / 0.261 without it (better in 2
    # scenes, worse in 1), people catastrophes 3/32 vs 2/32, PCDR 78.4 vs 80.9 %, E_H-col 0
    # both, objects unchanged. Held out (synth-v3 test, 24 scenes, against ours as in
    # reports/synth-v3-test24) it did not carry over: people 0.323 / 0.310 vs 0.327 / 0.321
    # (better in 6 scenes, worse in 5), objects 0.754 / 0.338 vs 0.724 / 0.303, PCDR 64.0 vs
    # 67.5 %. Try it with method.extras.joint_humans.enabled=true
    enabled: false
  ground_first:
    # synth-v3 tune, 12 scenes (recon-run -m method=ours data.split=tune
    # method.extras.ground_first.enabled=false,true, person_evidence off): people 0.293 /
    # 0.295 -> 0.279 / 0.285 m (mean / median; better in 6 scenes, worse in 1: 006_mixed),
    # people catastrophes 3 -> 2 of 32, PCDR 80.1 -> 79.3 %, E_H-depth 25.8 -> 22.8 %, objects
    # unchanged (0.504 -> 0.507 m). With person_evidence: people 0.252 / 0.265
    enabled: true
    # the regressor's depth error (synth-v2's calibration: ~6 %); synth-v3 tune, 24 scenes
    # (method.extras.ground_first.people_sigma=0.04,0.09): people 0.286 / 0.267 and 0.300 /
    # 0.266 m (mean / median) against 0.272 / 0.259 at 0.06, objects 0.421 / 0.348 and
    # 0.440 / 0.395 against 0.420 / 0.348: the calibrated value is the best of the three
    people_sigma: 0.06
    gate: 3.0
    # off: synth-v3 tune, 12 scenes (method.extras.ground_first.objects=false,true): 3
    # objects judged resting moved; objects 0.507 / 0.372 -> 0.444 / 0.372 m (007_occluded
    # 1.273 -> 0.301, 009_ho 0.109 -> 0.099, but 002_mixed's upturned board 0.097 -> 0.515 and
    # its people 0.283 -> 0.368), people 0.252 / 0.267 -> 0.251 / 0.268, PCDR 78.4 -> 74.2 %:
    # too few moves to decide. Try it with method.extras.ground_first.objects=true
    objects: false  # resting objects slid onto the people's plane too
    # the fewest people on the fitted plane for it to move anyone (1: whoever it finds). 3
    # (the plane's unknowns) was tested on a fresh split (recon-synth --seed 61 --count 24),
    # where no plane found 3: people 0.299 / 0.247 -> 0.328 / 0.291 m (mean / median; worse in
    # 6 scenes, better in none at 4 cm ties), PCDR 75.8 -> 72.2 %: kept at 1
    min_people: 1
    object_sigma: 0.2  # a silhouette-fitted object's depth uncertainty: its size spread
  person_evidence:
    # synth-v3 tune, 12 scenes, with ground_first: people 0.279 / 0.285 -> 0.252 / 0.265 m
    # (mean / median), E_H-depth 22.8 -> 3.1 %, PCDR 79.3 -> 77.6 % (people pairs the paper's
    # pull had put at one depth, right by the same-layer rule), objects unchanged
    enabled: true
  proxy_depth:
    # off: synth-v3 tune, 12 scenes (recon-run -m method=ours data.split=tune
    # method.extras.proxy_depth.enabled=false,true): 1.7x faster (scene seconds 452 -> 262 in
    # all, two jobs side by side), people better in 5 scenes and worse in 1 (001_ho: 0.285 ->
    # 0.467 m), mean 0.293 -> 0.302 m, one person pair colliding (E_H-col 0 -> 7.1 %),
    # objects 0.504 -> 0.497 m. Try it with method.extras.proxy_depth.enabled=true
    enabled: false
  along_rays:
    # off: people shift along their viewing rays at their own size instead of translating
    # freely, in both stages. synth-v3 tune, 24 scenes: people 0.260 / 0.248 -> 0.260 / 0.234 m
    # (mean / median; their error across the rays 0.100 -> 0.075 m per person, the
    # regressor's), objects 0.316 / 0.288 -> 0.300 / 0.296; tune-occluded: people 0.342 /
    # 0.261 -> 0.369 / 0.263, objects 0.347 / 0.315 -> 0.402 / 0.339 (interval of the mean
    # difference +0.2 to +13.5 cm), PCDR 84.7 -> 74.3 %, people catastrophes 12 -> 14 of 41:
    # it loses there (docs/results.md). Try it with method.extras.along_rays.enabled=true
    enabled: false
  occluders_hold:
    # off: a person removed as an occluder in an object's chosen fit does not move in the
    # joint stage (the object does). synth-v3 tune + tune-occluded, 48 scenes: people 0.301 /
    # 0.249 -> 0.301 / 0.236 m (mean / median), objects 0.334 / 0.314 -> 0.336 / 0.260, PCDR
    # 79.4 -> 80.9 %; held out: docs/results.md. Try it with
    # method.extras.occluders_hold.enabled=true; rate: uncertain slows such a person to
    # people_sigma z_p / (object_sigma z_o) of PHOSA's step instead of holding it: tuning
    # splits (48) people 0.301 / 0.249 -> 0.296 / 0.258, objects 0.334 / 0.314 -> 0.330 /
    # 0.297; fresh S91 + S93 (48) people 0.370 / 0.296 -> 0.361 / 0.317 (each split's median
    # lower, the pooled one higher): not adopted (docs/results.md)
    enabled: false
    rate: hold
    people_sigma: 0.06
    object_sigma: 0.1
  uncertain_steps:
    # off: people's joint-stage rates scaled by their depth uncertainty against the objects'
    # (recon.optimize.joint). synth-v3 tune, 24 scenes (object_sigma 0.2 / 0.1, people_sigma
    # 0.03): people 0.272 / 0.259 m (mean / median) -> 0.268 / 0.251, 0.257 / 0.234, 0.276 /
    # 0.240; objects 0.420 / 0.348 -> 0.403 / 0.334, 0.409 / 0.333, 0.389 / 0.326. Held out
    # at 0.06 / 0.1 (test + a fresh seed-61 split, 48 scenes): people 0.313 / 0.268 -> 0.306 /
    # 0.266 (better in 16 scenes, worse in 7), objects 0.599 / 0.289 -> 0.594 / 0.296: the
    # objects' median rose, against the rule set before the run (docs/results.md); a third
    # split (seed 71) agreed: objects 1.232 / 0.361 -> 1.249 / 0.387. Try it with
    # method.extras.uncertain_steps.enabled=true method.extras.uncertain_steps.object_sigma=0.1
    enabled: false
    people_sigma: 0.06  # the regressor's depth error (synth-v2's calibration: ~6 %)
    object_sigma: 0.1  # ours' fitted objects on tune: |z/z_true - 1| median 0.08, mean 0.11
  short_schedule:
    # synth-v3 tune, 12 scenes (recon-run -m method=ours data.split=tune, then
    # method.joint.iterations / lr and method.humans.iterations / lr overrides): PHOSA's 400
    # steps at lr 1e-3 gave people 0.252 / 0.267 m (mean / median), objects 0.507 / 0.372 m,
    # PCDR 78.4 %, E_HO-depth 8.3 %; 200 at 2e-3 0.250 / 0.266, 0.502 / 0.375, 78.4, 9.2; 100
    # at 4e-3 0.250 / 0.270, 0.498 / 0.384, 82.6, 9.0 (objects' median 1.2 cm worse). Float
    # rounding alone moves a scene's people by up to 0.8 cm and objects by 0.2 cm. Off: held
    # out (synth-v3 test, 24 scenes) at 0.5 people stayed (0.324 / 0.286 -> 0.327 / 0.284 m)
    # but person-object depth order did not: PCDR 62.9 -> 55.4 %, E_HO-depth 25.0 -> 37.1 %
    # (002_mixed, 013_ho, 014_mixed, 017_ho, 018_mixed; 018_mixed's objects 0.211 -> 0.523 m),
    # objects 0.737 / 0.310 -> 0.750 / 0.316 m; joint stage 7.1 -> 3.6 s per scene median. Try it
    # with method.extras.short_schedule.enabled=true
    enabled: false
    factor: 0.5  # of each stage's steps (PHOSA's 400), at its lr (1e-3) / factor
  contact_evidence:
    enabled: true
    weight: 100.0
    delta: 0.05
    expansion: 0.2
    min_overlap: 0.3
    min_visible: 0.3
    through: false
  subset_energy:
    # off: neither energy chooses better than the object stage's IoU rule on the tuning
    # splits (recon-run method=ours data.split=tune-occluded data.suite_scenes=24
    # method.extras.subset_energy.enabled=true [method.extras.subset_energy.at=end]):
    # tune-occluded objects 0.347 / 0.314 m (mean / median) -> 0.342 / 0.290 at start (better
    # in 5 scenes, worse in 6), PCDR 84.7 -> 76.4 %; at end 0.376 / 0.310 (better 0, worse 6);
    # tune 0.294 / 0.288 -> 0.301 / 0.283 and 0.333 / 0.337 (docs/results.md, "Occluded
    # objects"). Try it with method.extras.subset_energy.enabled=true
    enabled: false
    keep: 2
    at: start  # the scene's energy before the joint stage (start) or after it, run per fit (end)
