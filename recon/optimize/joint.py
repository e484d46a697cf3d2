"""Stage 3: the joint optimisation, PHOSA's joint stage with the paper's terms.

Adam (one learning rate, PHOSA's) on objects' translation, 6-D rotation and intrinsic scale
and on people's intrinsic scale about the camera centre (PHOSA: they slide along their
viewing rays) plus, where ``optimise_humans`` names it, their translation (the paper), on
``recon.optimize.joint_loss.joint_loss`` — PHOSA's terms, and the paper's collision and
person-person terms where the method's ``terms`` switch them on.

Ours' extras run here too, each a setting switched by the method's ``extras``: before the
steps the occluder order (``recon.optimize.occluder_order``), the contacts decided from the
image (``recon.extras.contact_evidence``), the ground plane's placement
(``recon.extras.ground_support``) and the depth search (``recon.optimize.depth_search``);
during them the collision ramp (``recon.optimize.collision_ramp``); the depth prior, the
reprojection anchor, the ground term and the part-to-part contacts are terms of the loss.

The steps end early, exactly, when one leaves every gradient and Adam's momentum at zero
(``recon.optimize.common.at_rest``; the record's ``at_rest`` names the iteration).
"""

from __future__ import annotations

from dataclasses import dataclass

import roma
import torch

from recon.extras.contact_evidence import decide_contacts, supported_people
from recon.extras.ground_support import GroundRecord, GroundSettings, place_on_ground
from recon.optimize.collision_ramp import collision_factor
from recon.optimize.common import (
    IterationCallback,
    StageRecord,
    Timer,
    at_rest,
    loss_camera,
    record_iteration,
)
from recon.optimize.depth_search import search_depths
from recon.optimize.joint_loss import (
    COLLISION_TERMS,
    JointEvidence,
    LossSettings,
    Pose,
    fixed_person_pose,
    joint_loss,
    log_depths,
    object_pose,
    person_pose,
    weighted_sum,
)
from recon.optimize.near_person import search_near_people
from recon.optimize.occluder_order import push_behind_occluders
from recon.optimize.pose_search import matrix_to_rot6d, rot6d_to_matrix
from recon.optimize.state import ObjectFit, Person, Placed, ray_direction
from recon.scene import Camera

HUMAN_DOF = ("scale", "translation", "ray")


@dataclass(frozen=True)
class JointStageSettings:
    iterations: int
    lr: float
    optimise_humans: tuple[str, ...]  # HUMAN_DOF
    loss: LossSettings
    log_every: int
    collision_ramp: float = 1.0  # ours' collision_ramp factor (1: off)
    depth_search: int = 0  # ours' depth_search candidates (0: off)
    depth_search_range: float = 0.4
    depth_search_people: bool = True
    occluder_order: bool = False  # ours' occluder_order
    occluder_margin: float = 0.0
    occluder_quantile: float = 0.9
    occluder_forward: float | None = None  # its forward size gate (spreads); None: back only
    ground: GroundSettings | None = None  # ours' ground_plane (None: off)
    # ours' contact decisions (expansion, min_overlap, min_visible, through); None: none
    contact_decision: tuple[float, float, float, bool] | None = None
    # ours' near_person: (offsets behind the person in m, min_gap, min_move, keep_order)
    near_person: tuple[tuple[float, ...], float, float, bool] | None = None
    # ours' uncertain_steps: (people's, objects' relative depth uncertainty); None: off
    uncertain_steps: tuple[float, float] | None = None
    # ours' occluders_hold: a person removed as an occluder of some object's fit (in front of
    # it, the object seen through them) does not move in this stage; the object does
    hold_occluders: bool = False
    # with hold_occluders: (people's, objects' relative depth uncertainty) to slow such a
    # person instead of holding it (``occluder_rates``); None: held (rate 0)
    occluder_sigmas: tuple[float, float] | None = None


def optimise_joint(people: list[Person], objects: list[ObjectFit], person_grids, object_grids,
                   camera: Camera, settings: JointStageSettings,
                   callback: IterationCallback | None = None) -> StageRecord:
    """Run stage 3 in place on ``people`` and ``objects``; returns the loss history."""
    record = StageRecord("joint")
    if settings.iterations == 0 or not (people or objects):
        return record
    device = (people[0].t0 if people else objects[0].vertices).device
    if settings.occluder_order and people and objects:
        # before the depth prior's anchor is taken: the pushed depth is the evidence
        record.meta["occluder_push"] = push_behind_occluders(
            people, objects, camera, loss_camera(camera, settings.loss.resolution),
            settings.occluder_margin, settings.occluder_quantile,
            forward=settings.occluder_forward is not None,
            size_gate=settings.occluder_forward or 0.0)
    contacts = []
    if settings.contact_decision is not None and people and objects:
        K = torch.as_tensor(camera.K, dtype=torch.float32, device=device)
        contacts = decide_contacts(people, objects, K, *settings.contact_decision)
        record.meta["contacts"] = [[people[c.person].id, objects[c.obj].id, c.body_part,
                                    c.object_part, c.overlap] for c in contacts]
    ground = None
    if settings.ground is not None:
        # before the depth prior's anchor: the plane's depth is the evidence
        ground = place_on_ground(people, objects, camera, settings.ground,
                                 supported_people(contacts))
        record.meta["ground_plane"] = ground_meta(ground)
    ev = JointEvidence(people, objects, person_grids, object_grids, camera, settings.loss,
                       device)
    ev.ground, ev.contacts = ground, contacts if "contact" in settings.loss.terms else []

    def state_poses() -> tuple[list[Pose], list[Pose]]:
        return [person_pose(p) for p in people], [object_pose(o) for o in objects]

    with torch.no_grad():
        ev.log_z0 = log_depths(ev, *state_poses())
    with Timer() as timer:
        if settings.near_person is not None and people and objects:
            offsets, min_gap, min_move, keep_order = settings.near_person
            # with keep_order the collisions count at their weight at the stage's end
            factor = collision_factor(settings.collision_ramp,
                                      settings.iterations - 1 if keep_order else 0,
                                      settings.iterations)

            def evaluate() -> tuple[float, float]:
                terms = joint_loss(ev, *state_poses())
                return float(weighted_sum(terms, factor)), float(terms.get("depth", 0.0))
            record.meta["near_person"] = search_near_people(
                people, objects, evaluate, offsets, min_gap, min_move, keep_order)
        if settings.depth_search > 1 and people and objects:
            record.meta["depth_search"] = search_depths(
                people if settings.depth_search_people else [], objects,
                lambda: joint_loss(ev, *state_poses()), settings.depth_search,
                settings.depth_search_range)
        rates: dict[int, float] = {}
        if settings.hold_occluders and objects:
            rates = occluder_rates(people, objects, settings.occluder_sigmas)
            record.meta["held"] = [people[k].id for k in sorted(rates) if rates[k] == 0.0]
            if settings.occluder_sigmas is not None:
                record.meta["occluder_rates"] = {people[k].id: r for k, r in sorted(rates.items())}
        params = _Parameters(people, objects, settings.optimise_humans, device, rates)
        # people held (no optimise_humans) and no object: nothing to move, no step
        steps = settings.iterations if params.tensors else 0
        groups = params.groups(settings.lr, settings.uncertain_steps)
        if settings.uncertain_steps is not None and people and objects:
            record.meta["people_rates"] = [g["lr"] / settings.lr for g in groups[:-1]]
        optimiser = torch.optim.Adam(groups, lr=settings.lr, foreach=True) if steps else None
        for it in range(steps):
            optimiser.zero_grad(set_to_none=True)
            terms = joint_loss(ev, *params.poses())
            total = weighted_sum(terms, collision_factor(settings.collision_ramp, it,
                                                         settings.iterations))
            total.backward()
            optimiser.step()
            # the collision ramp reweights with the iteration: at rest only if no collision
            # term can pull (a zero penetration sum has a zero gradient) or nothing ramps
            rest = at_rest(params.tensors, optimiser) and (
                settings.collision_ramp == 1.0
                or all(float(terms[k].detach()) == 0.0 for k in COLLISION_TERMS if k in terms))
            record_iteration("joint", it, it + 1 if rest else settings.iterations,
                             settings.log_every, terms, total, params.tensors, record,
                             callback, lambda: params.meshes(ev))
            if rest:  # nothing moves any more: the remaining steps would repeat this one
                record.meta["at_rest"] = it
                break
    params.write_back()
    record.seconds = timer.seconds
    return record


def occluder_rates(people: list[Person], objects: list[ObjectFit],
                   sigmas: tuple[float, float] | None) -> dict[int, float]:
    """Each person some object is seen through (among its fit's removed occluders): the
    fraction of PHOSA's step it takes. Without ``sigmas`` 0 (held); with (sigma_p, sigma_o)
    the ratio of the two depth uncertainties in metres, sigma_p z_p / (sigma_o z_o), least
    over the objects seen through it, at most 1: the pair's push moves each by its share of
    what neither's evidence pins down."""
    out: dict[int, float] = {}
    with torch.no_grad():
        for k, p in enumerate(people):
            behind = [o for o in objects if p.id in o.occluders]
            if not behind:
                continue
            if sigmas is None:
                out[k] = 0.0
                continue
            z_p = float(p.world("proxy").mean(0)[2])
            out[k] = min(1.0, min(sigmas[0] * z_p / (sigmas[1] * float(o.pose.translation()[2]))
                                  for o in behind))
    return out


def ground_meta(rec: GroundRecord) -> dict:
    """The plane (normal, camera height, pitch and roll in degrees), each instance's decision
    and each move, for the stage record."""
    out: dict = {"decisions": rec.decisions, "moved": rec.moved}
    if rec.plane is not None:
        out.update(normal=[float(v) for v in rec.plane.normal], height=rec.plane.height,
                   pitch_roll=list(rec.plane.pitch_roll),
                   supports=[[float(v) for v in s.current] for s in rec.supports])
    return out


class _Parameters:
    """PHOSA's parameters: people's intrinsic scale (and translation), objects' 6-D rotation,
    translation and intrinsic scale, started where the state is."""

    def __init__(self, people: list[Person], objects: list[ObjectFit],
                 optimise: tuple[str, ...], device, rates: dict[int, float] | None = None):
        self.people, self.objects = people, objects
        # person k moves by rates[k] of its parameters' change (0: held, no gradient)
        self.rates = dict(rates or {})
        n = len(people)
        self.fixed = [fixed_person_pose(p) for p in people]  # constant here: taken once
        self.s_p = torch.ones(n, device=device, requires_grad="scale" in optimise)
        self.dt = torch.zeros(n, 3, device=device, requires_grad="translation" in optimise)
        # ours' along_rays: a shift along each person's viewing ray (through its origin) at
        # its own size, the ray's direction taken once
        self.dl = torch.zeros(n, 1, device=device, requires_grad="ray" in optimise)
        self.ray = torch.stack([ray_direction(p) for p in people]) if n else None
        self.tensors = [t for t in (self.s_p, self.dt, self.dl) if t.requires_grad and n]
        if objects:
            with torch.no_grad():
                R0 = torch.stack([o.pose.rotation() for o in objects])
                t0 = torch.stack([o.pose.translation() for o in objects])
                s0 = torch.stack([o.pose.log_s.exp() for o in objects])
            self.r6 = matrix_to_rot6d(R0).clone().requires_grad_(True)
            self.t = t0.clone().requires_grad_(True)
            self.s_o = s0.clone().requires_grad_(True)
            self.tensors += [self.r6, self.t, self.s_o]

    def groups(self, lr: float, sigmas: tuple[float, float] | None) -> list[dict]:
        """Adam's parameter groups: each at ``lr``, or with ``sigmas`` (people's, objects'
        relative depth uncertainty) the people's scale at lr sigma_p / (sigma_o z_o) and
        their translation at lr sigma_p z_p / (sigma_o z_o) (z: mean depths now), so that a
        person's step along its rays over an object's is their uncertainties' ratio; the
        object parameters last."""
        if sigmas is None or not self.people or not self.objects:
            return [{"params": self.tensors, "lr": lr}]
        people = [t for t in (self.s_p, self.dt, self.dl) if t.requires_grad]
        rest = [t for t in self.tensors if all(t is not q for q in people)]
        with torch.no_grad():
            z_o = float(self.t[:, 2].mean())
            z_p = float(torch.stack([f.place(p.body_proxy, "proxy").mean(0)[2]
                                     for p, f in zip(self.people, self.fixed, strict=True)]
                                    ).mean())
        ratio = sigmas[0] / (sigmas[1] * z_o)
        out = [{"params": [t], "lr": lr * (ratio if t is self.s_p else ratio * z_p)}
               for t in people]
        return out + [{"params": rest, "lr": lr}]

    def poses(self) -> tuple[list[Pose], list[Pose]]:
        people = [person_pose(p, self._scale(k), self._shift(k), self.fixed[k])
                  for k, p in enumerate(self.people)]
        objects = []
        if self.objects:
            R = rot6d_to_matrix(self.r6)
            objects = [Pose(R[k], self.t[k], self.s_o[k]) for k in range(len(self.objects))]
        return people, objects

    def _at_rate(self, k: int, value: torch.Tensor, rest: float) -> torch.Tensor:
        """Person k's ``value`` moved from ``rest`` by its rate: held (no gradient) at 0,
        itself at 1."""
        rate = self.rates.get(k, 1.0)
        if rate == 0.0:
            return value.detach()
        return value if rate == 1.0 else rest + rate * (value - rest)

    def _scale(self, k: int) -> torch.Tensor:
        """Person k's scale about the camera centre in the stage, at its rate."""
        return self._at_rate(k, self.s_p[k], 1.0)

    def _shift(self, k: int) -> torch.Tensor:
        """Person k's translation in the stage: free (the paper), along its ray, or none;
        at its rate."""
        shift = self.dt[k] + self.dl[k] * self.ray[k] if self.dl.requires_grad else self.dt[k]
        return self._at_rate(k, shift, 0.0)

    def meshes(self, ev: JointEvidence) -> dict:
        people, objects = self.poses()
        out = {p.id: (q.s * p.body_full @ q.R.T + q.T).detach().cpu().numpy()
               for p, q in zip(self.people, people, strict=True)}
        out.update({o.id: (q.s * o.vertices @ q.R.T + q.T).detach().cpu().numpy()
                    for o, q in zip(self.objects, objects, strict=True)})
        return out

    def write_back(self) -> None:
        with torch.no_grad():
            for k, p in enumerate(self.people):
                p.dt = (p.dt + self._shift(k)).detach()
                p.log_s = (p.log_s + torch.log(self._scale(k))).detach()
            if not self.objects:
                return
            R = rot6d_to_matrix(self.r6)
            for k, o in enumerate(self.objects):
                o.pose.omega = roma.rotmat_to_rotvec(R[k] @ o.pose.R0.T).detach()
                o.pose.uvl = Placed.project(self.t[k], o.pose.intrinsics).detach()
                o.pose.log_s = torch.log(self.s_o[k]).detach()
        for t in self.tensors:
            t.requires_grad_(False)
