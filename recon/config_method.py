"""The method group's schema (``conf/method/*.yaml``): the three stages, ours' extras and
PHOSA's released constants. Registered with the rest through ``recon.config.Config``."""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING


@dataclass
class HumanWeights:
    collision: float = 10.0
    depth: float = 1.0  # PHOSA's ordinal depth (pixel sum at 640 px / pairs)
    interaction: float = 0.01


@dataclass
class HumansStage:
    enabled: bool = True
    iterations: int = 60
    lr: float = 0.01
    optimise: list[str] = field(default_factory=lambda: ["rotation", "translation", "scale"])
    weights: HumanWeights = field(default_factory=HumanWeights)


@dataclass
class ObjectsStage:
    exemplars: int = 2  # exemplar meshes tried per category
    hypotheses: int = 32  # initial rotations per exemplar and target (coarse pass)
    iterations: int = 40  # refinement iterations of the best few hypotheses
    lr: float = 0.05  # rotation step (axis-angle, radians)
    resolution: int = 128  # silhouette crop size in pixels of the refinement
    inpainting: bool = True  # fit on inpainted occluder subsets
    eta: bool = True  # no-occlusion indicator in the masked L2
    edge_weight: float = 0.5  # chamfer term on mask edges


@dataclass
class JointWeights:
    h_collision: float = 10.0
    h_depth: float = 1.0
    h_interaction: float = 0.01
    ho_collision: float = 10.0
    ho_depth: float = 1.0
    ho_interaction: float = 0.05
    ho_interaction_fine: float = 0.2
    occ_sil: float = 10.0
    scale_prior: float = 0.1


@dataclass
class JointStage:
    enabled: bool = True
    iterations: int = 150
    lr: float = 0.01
    optimise_humans: list[str] = field(default_factory=lambda: ["translation", "scale"])
    lr_rotation: float = 0.003  # objects' rotation (axis-angle, rad per step)
    # human-object collision ignores hands and the gripped part of held objects
    grip_exclusion: bool = False
    weights: JointWeights = field(default_factory=JointWeights)


@dataclass
class DepthSearchExtra:
    """Before the joint stage's steps, slide each instance along its viewing rays."""

    enabled: bool = False
    candidates: int = 9  # depths tried per instance
    range: float = 0.4  # within exp(+-range) of where it is
    people: bool = True  # people slide too (before the objects)


@dataclass
class PairDepthExtra:
    """Depth order as a mean over each pair's contested pixels (joint stage) and a mean over
    the image (human stage), with these weights, instead of PHOSA's pixel sums."""

    enabled: bool = False
    humans_depth: float = 300.0  # human stage, mean over the image's pixels
    h_depth: float = 10.0  # joint stage, per pair
    ho_depth: float = 10.0


@dataclass
class CollisionRampExtra:
    enabled: bool = False
    factor: float = 20.0  # collision weights grow geometrically to this multiple


@dataclass
class ReprojectionExtra:
    """Keep each person's image position (centroid reprojection) in both stages."""

    enabled: bool = False
    humans: float = 50.0
    joint: float = 50.0


@dataclass
class HumanScalePriorExtra:
    """A scale prior on people in the human stage: sum (s - 1)^2."""

    enabled: bool = False
    weight: float = 10.0


@dataclass
class DepthPriorExtra:
    """Joint stage: sum_i ((log z_i - log z_i0) / sigma_i)^2 — an instance moves in depth as
    far as its depth is uncertain: people by ``people_sigma`` (a weak-perspective regressor's
    relative depth error), objects by their category's relative size spread."""

    enabled: bool = False
    weight: float = 5.0
    people_sigma: float = 0.3


@dataclass
class IouSubsetExtra:
    """Choose the occluder subset by each fit's soft IoU with its own target instead of the
    paper's lowest L_occ-sil, which compares sums over different targets
    (recon.optimize.objects.best_fit)."""

    enabled: bool = False


@dataclass
class OccluderOrderExtra:
    """Joint stage: an object whose chosen occluder subset removed people first slides back
    along its viewing rays until it lies ``margin`` metres behind them where they overlap (at
    the ``quantile`` of those pixels; recon.optimize.joint._push_behind_occluders)."""

    enabled: bool = False
    margin: float = 0.0
    quantile: float = 0.9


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
    occluder_order: OccluderOrderExtra = field(default_factory=OccluderOrderExtra)


@dataclass
class PhosaClassWeights:
    """One row of PHOSA's per-class loss weights."""

    inter: float = MISSING
    depth: float = MISSING
    inter_part: float = MISSING
    sil: float = MISSING
    collision: float = MISSING  # listed by the release, never computed
    scale: float = MISSING
    scale_person: float = MISSING


@dataclass
class PhosaObjects:
    """PHOSA's object pose search: random rotations, each refined on its mask."""

    hypotheses: int = 2000  # rotations drawn uniformly on SO(3)
    batch: int = 500  # hypotheses rendered together
    iterations: int = 50  # Adam steps per hypothesis
    lr: float = 1e-3
    edge_weight: float = 0.5  # chamfer on mask edges
    offscreen_weight: float = 1000.0
    edge_kernel: int = 7  # edge band max-pool at the reference crop
    edge_power: float = 0.5  # EDT ** power
    reference_resolution: int = 256  # the crop the sums are counted at
    resolution: int = 32  # the crop rendered; sums rescaled to the reference


@dataclass
class PhosaStage:
    """PHOSA as released: its object search and joint stage replace ours' (enabled)."""

    enabled: bool = False
    iterations: int = 400
    lr: float = 1e-3
    silhouette_resolution: int = 64  # joint silhouettes (a ratio to the kept pixels)
    max_gap: float = 2.0  # depth difference clamp
    weights: dict[str, PhosaClassWeights] = field(default_factory=dict)  # per class + default
    z_threshold: dict[str, float] = field(default_factory=dict)  # interaction z gap per class
    objects: PhosaObjects = field(default_factory=PhosaObjects)


@dataclass
class MethodConfig:
    name: str = MISSING
    humans: HumansStage = field(default_factory=HumansStage)
    objects: ObjectsStage = field(default_factory=ObjectsStage)
    joint: JointStage = field(default_factory=JointStage)
    extras: Extras = field(default_factory=Extras)
    phosa: PhosaStage = field(default_factory=PhosaStage)
