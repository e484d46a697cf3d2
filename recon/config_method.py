"""The method group's schema (``conf/method/*.yaml``): the three stages and ours' extras.

Every value's one home is its YAML: ``phosa.yaml`` holds PHOSA's released constants,
``paper.yaml`` the paper's additions on top of it, ``ours.yaml`` the extras on top of the
paper; the fields here have no defaults (MISSING) except the switches (a stage or an extra
off, a term on), so a value no file sets fails loudly instead of taking a second, silent
default. Registered with the rest through ``recon.config.Config``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING


@dataclass
class PoseSearch:
    """PHOSA's object pose search: random rotations, each refined on the target mask."""

    hypotheses: int = MISSING  # rotations drawn uniformly on SO(3)
    batch: int = MISSING  # hypotheses rendered together
    iterations: int = MISSING  # Adam steps per hypothesis
    lr: float = MISSING
    edge_weight: float = MISSING  # chamfer on mask edges
    offscreen_weight: float = MISSING
    edge_kernel: int = MISSING  # edge band max-pool at the reference crop
    edge_power: float = MISSING  # EDT ** power
    reference_resolution: int = MISSING  # the crop the pixel sums are counted at
    resolution: int = MISSING  # the crop rendered; sums rescaled to the reference


@dataclass
class ObjectsStage:
    """Stage 2: each object's pose (and exemplar) from its mask by the pose search."""

    exemplars: int = MISSING  # the category's first N library exemplars tried
    occluder_subsets: bool = MISSING  # fit on inpainted occluder subsets too (the paper)
    eta: bool = MISSING  # keep only the no-occlusion indicator's pixels (PHOSA's target >= 0)
    search: PoseSearch = field(default_factory=PoseSearch)


@dataclass
class HumanTerms:
    h_collision: bool = True
    h_depth: bool = True
    h_interaction: bool = True


@dataclass
class HumansStage:
    """Stage 1 (the paper's): each person's R, t, s on L_HHI."""

    enabled: bool = False
    iterations: int = MISSING
    lr: float = MISSING
    optimise: list[str] = MISSING
    # weights: the joint stage's person row (collision, depth, inter), its h_z_threshold
    terms: HumanTerms = field(default_factory=HumanTerms)


@dataclass
class PhosaClassWeights:
    """One row of PHOSA's per-class loss weights."""

    inter: float = MISSING
    depth: float = MISSING
    inter_part: float = MISSING
    sil: float = MISSING
    collision: float = MISSING
    scale: float = MISSING
    scale_person: float = MISSING


@dataclass
class JointTerms:
    """Which terms of the joint loss a method computes (``recon.optimize.joint_loss``)."""

    sil: bool = True
    depth: bool = True
    inter: bool = True
    inter_part: bool = True
    scale: bool = True
    scale_person: bool = True
    h_collision: bool = True
    ho_collision: bool = True
    h_interaction: bool = True


@dataclass
class JointStage:
    """Stage 3: PHOSA's joint stage, plus the paper's terms where ``terms`` switch them on."""

    enabled: bool = False
    iterations: int = MISSING
    lr: float = MISSING
    optimise_humans: list[str] = MISSING  # scale (PHOSA), translation (the paper)
    terms: JointTerms = field(default_factory=JointTerms)
    eta: bool = MISSING  # the silhouette keeps eta's pixels (PHOSA's target >= 0)
    silhouette_resolution: int = MISSING  # crop of each object's silhouette term
    max_gap: float = MISSING  # depth difference clamp
    weights: dict[str, PhosaClassWeights] = field(default_factory=dict)  # class + default
    z_threshold: dict[str, float] = field(default_factory=dict)  # interaction z gap per class
    # person-person interaction (weight: the person row's inter): two people whose image
    # boxes overlap and whose z gap is below this (m)
    h_z_threshold: float = MISSING


@dataclass
class DepthSearchExtra:
    """Before the joint stage's steps, slide each instance along its viewing rays."""

    enabled: bool = False
    candidates: int = MISSING  # depths tried per instance
    range: float = MISSING  # within exp(+-range) of where it is
    people: bool = MISSING  # people slide too (before the objects)


@dataclass
class PairDepthExtra:
    """Depth order normalised per pair (joint stage) and over the image (human stage),
    with these weights, instead of PHOSA's pixel sums over the overlapping pairs."""

    enabled: bool = False
    humans_depth: float = MISSING  # human stage, mean over the image's pixels
    h_depth: float = MISSING  # joint stage, per pair
    ho_depth: float = MISSING


@dataclass
class CollisionRampExtra:
    enabled: bool = False
    factor: float = MISSING  # collision weights grow geometrically to this multiple


@dataclass
class ReprojectionExtra:
    """Keep each person's image position (centroid reprojection) in both stages."""

    enabled: bool = False
    humans: float = MISSING
    joint: float = MISSING


@dataclass
class HumanScalePriorExtra:
    """A scale prior on people in the human stage: sum (s - 1)^2."""

    enabled: bool = False
    weight: float = MISSING


@dataclass
class DepthPriorExtra:
    """Joint stage: sum_i ((log z_i - log z_i0) / sigma_i)^2 (``recon.losses.depth_prior``)."""

    enabled: bool = False
    weight: float = MISSING
    people_sigma: float = MISSING
    # an object's relative depth uncertainty beyond its category's size spread (the silhouette
    # fit's own error): sigma = sqrt(spread^2 + object_fit_sigma^2)
    object_fit_sigma: float = 0.0


@dataclass
class IouSubsetExtra:
    """Choose the occluder subset by each fit's soft IoU with its own target instead of the
    paper's lowest L_occ-sil (``recon.optimize.subset_rule``)."""

    enabled: bool = False
    # how the exemplars fitted to one target are chosen between: "iou" (as the subsets) or
    # "loss" (the paper's L_occ-sil, comparable between fits to the same target)
    exemplar_rule: str = "iou"


@dataclass
class PrunedSearchExtra:
    """Object stage: every starting rotation scored with one forward render, only the
    ``survivors`` best refined (``recon.optimize.pruned_search``)."""

    enabled: bool = False
    hypotheses: int = MISSING  # rotations scored (PHOSA's draw)
    survivors: int = MISSING  # the best-scoring refined, per exemplar
    iterations: int = MISSING  # Adam steps on them


@dataclass
class JointHumansExtra:
    """The paper's human stage is skipped: people keep the regressor's pose and placement
    until the joint stage, whose person-person terms (collision, depth, interaction) then act
    on them with everything else."""

    enabled: bool = False


@dataclass
class VisibleRotationExtra:
    """Object stage: every inpainted occluder-subset target refines the plain candidate's fit
    (its rotation; ``iterations`` steps) instead of a pose search of its own
    (``recon.optimize.visible_rotation``)."""

    enabled: bool = False
    iterations: int = MISSING  # search-loss steps on each inpainted target


@dataclass
class SubsetBoundExtra:
    """Object stage: an occluder the boxes name counts only if its mask comes within
    ``reach`` pixels of the object's visible mask (``recon.perception.occluders``)."""

    enabled: bool = False
    reach: float = MISSING  # pixels


@dataclass
class OccluderOrderExtra:
    """Joint stage: an object whose chosen occluder subset removed people first slides back
    along its viewing rays until it lies ``margin`` metres behind them where they overlap
    (``recon.optimize.occluder_order``); with ``forward`` one found far behind them comes
    forward to the same place, its size kept within ``size_gate`` spreads of its prior."""

    enabled: bool = False
    margin: float = MISSING
    quantile: float = MISSING
    forward: bool = False
    size_gate: float = 2.0  # category size spreads below the mean an object may shrink to


@dataclass
class NearPersonExtra:
    """Joint stage: an object fitted far behind a person whose mask overlaps its box also tries
    that person's depth, ``offsets`` metres behind them, at its own size; the lower joint loss
    wins (``recon.optimize.near_person``). ``min_gap``: how much nearer (a fraction of the
    object's depth) the person must be; ``min_move``: how much nearer a candidate must bring
    the object."""

    enabled: bool = False
    offsets: list[float] = field(default_factory=lambda: [0.0, 0.25, 0.5, 0.75])
    min_gap: float = 0.15
    min_move: float = 0.0  # a candidate must bring the object this fraction nearer
    keep_order: bool = False  # a candidate must not raise the depth-order term


@dataclass
class GroundPlaneExtra:
    """Joint stage: a support plane fitted robustly to the standing people's soles and the
    resting objects' support points (``recon.extras.ground_plane``); before the steps every
    instance judged on it slides along its viewing rays onto it, weighted by its depth
    uncertainty (``recon.extras.ground_support``); during them ``weight`` x sum (log k /
    sigma)^2 keeps it there."""

    enabled: bool = False
    people_sigma: float = MISSING  # a regressed person's relative depth uncertainty
    object_sigma: float = MISSING  # a silhouette-fitted object's
    gate: float = MISSING  # inlier test after the robust fit, standard deviations
    objects: bool = MISSING  # resting objects join the fit and are placed
    weight: float = MISSING


@dataclass
class ContactEvidenceExtra:
    """Joint stage: person-object contacts decided once from the image (2D part boxes, the
    person's mask, the occluder subsets; ``recon.extras.contact_evidence``) and a robust
    part-to-part loss on them in place of PHOSA's centroid terms (inter, inter_part)."""

    enabled: bool = False
    weight: float = MISSING
    delta: float = MISSING  # pseudo-Huber scale (m)
    expansion: float = MISSING  # both part boxes grown by 1 + expansion
    min_overlap: float = MISSING  # of the smaller box
    min_visible: float = MISSING  # of the body part's projected vertices in the person's mask
    # also decide pairs whose object was seen through the person (its occluder subset
    # removed them: a held bat behind the body, a bicycle its rider hides)
    through: bool = False


@dataclass
class ProxyDepthExtra:
    """Human and joint stages: the depth-order term renders people's collision proxies
    (1,226 faces for anny) instead of their full meshes (27,420), a faster render of the same
    bodies at the loss's low resolution; the metrics still score the full meshes."""

    enabled: bool = False


@dataclass
class ShortScheduleExtra:
    """Human and joint stages: ``factor`` times each stage's Adam steps (PHOSA's 400) at its
    learning rate divided by ``factor`` (PHOSA's 1e-3): the same path length Adam can cover
    in fewer steps. An approximation, measured on the tuning split."""

    enabled: bool = False
    factor: float = MISSING


@dataclass
class GroundFirstExtra:
    """Before the human stage: the ground plane (``recon.extras.ground_plane``) fitted
    robustly to the regressed soles of the people the evidence shows standing, and each of
    them slid along its viewing rays onto it by its share of the residual
    (``recon.extras.ground_support``). A regressor's per-person depth error (a body's size
    regressed to the mean) averages out over the people standing on one floor. Objects are
    left to the joint stage."""

    enabled: bool = False
    people_sigma: float = MISSING  # a regressed person's relative depth uncertainty
    gate: float = MISSING  # inlier test after the robust fit, standard deviations
    # resting objects (wheels, a bench's legs, a board) are slid onto the people's plane too
    # (they do not join its fit), by their share of the residual under object_sigma
    objects: bool = False
    object_sigma: float = 0.2  # a silhouette-fitted object's: its category's real size spread
    # the fewest people on the plane (inliers of its fit) for it to move anyone
    min_people: int = 1


@dataclass
class PersonEvidenceExtra:
    """Human and joint stages: people are tied to each other by evidence only (collision,
    depth order, ours' ground plane); the paper's person-person interaction term
    (h_interaction: the squared distance between the centroids of people whose boxes overlap
    and whose depths are within ``h_z_threshold``, least when they coincide, which two people
    never do) is dropped."""

    enabled: bool = False


@dataclass
class OccludersHoldExtra:
    """Joint stage: a person removed as an occluder in some object's chosen fit (the object
    seen through them, behind them) holds its place; the person-object terms move the object,
    whose depth a fit to what is left of it gives far less well than the regressor gives the
    person's. ``rate: uncertain`` slows such a person instead of holding it: it takes the
    fraction people_sigma z_p / (object_sigma z_o) of PHOSA's step (the two depth
    uncertainties in metres; the least over the objects seen through it, at most 1)."""

    enabled: bool = False
    rate: str = "hold"  # hold (rate 0) | uncertain
    people_sigma: float = 0.06  # a regressed person's relative depth uncertainty
    object_sigma: float = 0.1  # a fitted object's (tune: |z/z_true - 1| mean 0.11)


@dataclass
class AlongRaysExtra:
    """Human and joint stages: people move only along their viewing rays (their scale about
    the camera centre, which keeps their image position); their free 3D translation, through
    which the coherence terms moved them sideways off the image evidence, is not optimised."""

    enabled: bool = False


@dataclass
class UncertainStepsExtra:
    """Joint stage: who moves is decided by uncertainty. Adam moves each parameter by about
    its learning rate per step, so PHOSA's single rate moves a person at depth z by z x lr
    along its rays (its relative scale) and an object by lr metres: people, whose depth a
    regressor gives to ``people_sigma``, would move several times farther than objects,
    whose depth a silhouette gives only to ``object_sigma``. The people's rates are scaled so
    that a person's depth step over an object's is people_sigma z_p / (object_sigma z_o)
    (z: the mean depths of the scene's people and objects); objects keep PHOSA's rate."""

    enabled: bool = False
    people_sigma: float = 0.06  # a regressed person's relative depth uncertainty
    object_sigma: float = 0.1  # a fitted object's (tune: |z/z_true - 1| mean 0.11)


@dataclass
class SubsetEnergyExtra:
    """Between the human and joint stages: each object's occluder subset is chosen by the
    scene's joint energy among the object stage's ``keep`` best fits (and the plain one),
    every fit's silhouette scored on the detected mask with the plain candidate's eta
    (``recon.optimize.subset_energy``)."""

    enabled: bool = False
    keep: int = 2  # the object stage's best fits compared (its winner first)
    at: str = "start"  # scored before the joint stage (start) or after it, run per fit (end)


@dataclass
class Extras:
    """What ours adds to the paper; each is switched here and ablated by its own file."""

    depth_search: DepthSearchExtra = field(default_factory=DepthSearchExtra)
    pair_depth: PairDepthExtra = field(default_factory=PairDepthExtra)
    collision_ramp: CollisionRampExtra = field(default_factory=CollisionRampExtra)
    reprojection: ReprojectionExtra = field(default_factory=ReprojectionExtra)
    human_scale_prior: HumanScalePriorExtra = field(default_factory=HumanScalePriorExtra)
    depth_prior: DepthPriorExtra = field(default_factory=DepthPriorExtra)
    iou_subset: IouSubsetExtra = field(default_factory=IouSubsetExtra)
    pruned_search: PrunedSearchExtra = field(default_factory=PrunedSearchExtra)
    subset_bound: SubsetBoundExtra = field(default_factory=SubsetBoundExtra)
    visible_rotation: VisibleRotationExtra = field(default_factory=VisibleRotationExtra)
    joint_humans: JointHumansExtra = field(default_factory=JointHumansExtra)
    occluder_order: OccluderOrderExtra = field(default_factory=OccluderOrderExtra)
    near_person: NearPersonExtra = field(default_factory=NearPersonExtra)
    ground_plane: GroundPlaneExtra = field(default_factory=GroundPlaneExtra)
    contact_evidence: ContactEvidenceExtra = field(default_factory=ContactEvidenceExtra)
    proxy_depth: ProxyDepthExtra = field(default_factory=ProxyDepthExtra)
    ground_first: GroundFirstExtra = field(default_factory=GroundFirstExtra)
    person_evidence: PersonEvidenceExtra = field(default_factory=PersonEvidenceExtra)
    short_schedule: ShortScheduleExtra = field(default_factory=ShortScheduleExtra)
    uncertain_steps: UncertainStepsExtra = field(default_factory=UncertainStepsExtra)
    along_rays: AlongRaysExtra = field(default_factory=AlongRaysExtra)
    occluders_hold: OccludersHoldExtra = field(default_factory=OccludersHoldExtra)
    subset_energy: SubsetEnergyExtra = field(default_factory=SubsetEnergyExtra)


@dataclass
class MethodConfig:
    name: str = MISSING
    humans: HumansStage = field(default_factory=HumansStage)
    objects: ObjectsStage = field(default_factory=ObjectsStage)
    joint: JointStage = field(default_factory=JointStage)
    extras: Extras = field(default_factory=Extras)
