"""Ours' ground plane (extra ``ground_plane``): one support plane under the scene, fitted
robustly to the support points of the instances judged to stand on it, and the depth at
which each instance's viewing rays put its support point on it.

The plane in camera coordinates (x right, y down, z forward) is ``n . x + h = 0`` with ``n``
its unit up normal and ``h > 0`` the camera's height above it. Its tilt is unknown (no EXIF
gives the camera's pitch or roll): ``n = Rz(roll) @ (0, -cos(pitch), -sin(pitch))``, a camera
looking down by ``pitch`` (rad).

A support point x (a person's sole, a wheel's lowest point) sits on the ray through its
pixel; the plane meets that ray at ``k * x`` with ``k = h / (-n . x)``. Its residual is
``log k`` — the relative depth change that puts it on the plane, in the units its depth
uncertainty sigma is given in (a regressor's ~6 %, a silhouette fit's 15-20 %) — so the fit
is a weighted robust average over the instances' implied camera heights, and a point's
inlier test reads "on the plane within its own depth uncertainty". Points at or above the
horizon (``-n . x <= 0``) can meet no ground plane and count as outliers.

The fit: a grid over (pitch, roll) with each cell's height a weighted median, then IRLS
(Gauss-Newton with Geman-McClure weights: a bounded loss, so a few points well off the plane
cannot tilt it) over (pitch, roll, log h), then a least-squares refit on the inliers.
Standing people's up directions (their bodies are perpendicular to the ground) and a weak
prior on the tilt enter as extra residuals. No gradient flows through the fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from recon.errors import ReconError
from recon.losses._checks import check_shape

GRID_PITCH = (-30.0, 50.0, 2.0)  # degrees: start, stop, step of the initial grid
GRID_ROLL = (-24.0, 24.0, 2.0)
IRLS_STEPS = 40


@dataclass(frozen=True)
class Plane:
    """``normal . x + height = 0``: normal (3,) unit, pointing up; height: the camera's
    height above the plane (m)."""

    normal: Tensor  # (3,)
    height: float

    def heights(self, points: Tensor) -> Tensor:
        """(N,) signed height above the plane of points (N, 3)."""
        return points @ self.normal.to(points) + self.height

    def ray_factors(self, points: Tensor) -> Tensor:
        """(N,) k with ``k * x`` on the plane for each point x (N, 3) (inf at or above the
        horizon): sliding a point's instance along its viewing rays by k puts it there."""
        down = -(points @ self.normal.to(points))
        return torch.where(down > 1e-9, self.height / down.clamp(min=1e-9),
                           torch.full_like(down, math.inf))

    @property
    def pitch_roll(self) -> tuple[float, float]:
        """(pitch, roll) in degrees."""
        n = self.normal.double()
        pitch = math.asin(max(-1.0, min(1.0, float(-n[2]))))
        roll = math.atan2(float(n[0]), float(-n[1]))
        return math.degrees(pitch), math.degrees(roll)


@dataclass(frozen=True)
class PlaneFit:
    plane: Plane
    residuals: Tensor  # (N,) log k of each support point (inf above the horizon)
    inliers: Tensor  # (N,) bool: |residual| <= gate * sqrt(sigma^2 + plane variance)
    spread: Tensor  # (N,) the plane's own standard deviation of log k at each point's ray


def plane_normal(pitch: Tensor, roll: Tensor) -> Tensor:
    """(..., 3) unit up normals for pitch, roll (...) in radians."""
    c = torch.cos(pitch)
    return torch.stack([torch.sin(roll) * c, -torch.cos(roll) * c, -torch.sin(pitch)], -1)


def weighted_median(values: Tensor, weights: Tensor) -> Tensor:
    """(...) the weighted median along the last axis of values, weights (..., N): the
    smallest value whose cumulative weight reaches half the total."""
    order = values.argsort(-1)
    v = values.gather(-1, order)
    w = weights.expand_as(values).gather(-1, order)
    cum = w.cumsum(-1)
    idx = (cum < 0.5 * cum[..., -1:]).sum(-1, keepdim=True).clamp(max=v.shape[-1] - 1)
    return v.gather(-1, idx).squeeze(-1)


def log_residuals(points: Tensor, normal: Tensor, log_height: Tensor) -> Tensor:
    """(..., N) log k = log h - log(-n . x) for points (N, 3), normals (..., 3), log h (...);
    inf at or above the horizon."""
    down = -(normal[..., None, :] * points).sum(-1)
    safe = torch.log(down.clamp(min=1e-9))
    return torch.where(down > 1e-9, log_height[..., None] - safe, torch.full_like(down, math.inf))


def _angle(a: Tensor, b: Tensor) -> Tensor:
    """(...) angle (rad) between unit vectors a (..., 3) and b (..., 3), differentiable."""
    return torch.atan2(torch.linalg.cross(a, b).norm(dim=-1).clamp(min=1e-12), (a * b).sum(-1))


def _residual_vector(theta: Tensor, points: Tensor, sigma: Tensor, ups: Tensor,
                     up_sigma: float, tilt_sigma: Tensor) -> Tensor:
    """Whitened residuals of theta = (pitch, roll, log h): the points', the ups', the tilt
    prior's (pitch and roll about 0, tilt_sigma (2,))."""
    n = plane_normal(theta[0], theta[1])
    r = [log_residuals(points, n, theta[2]) / sigma]
    if len(ups):
        r.append(_angle(ups, n.expand_as(ups)) / up_sigma)
    r.append(theta[:2] / tilt_sigma)
    return torch.cat(r)


def _gauss_newton(theta: Tensor, weights_of, points, sigma, ups, up_sigma, tilt_sigma,
                  steps: int) -> Tensor:
    """Reweighted Gauss-Newton on theta; ``weights_of(residuals)`` gives each residual's
    weight (the priors always 1)."""
    def f(t):
        return _residual_vector(t, points, sigma, ups, up_sigma, tilt_sigma)

    m = len(points) + len(ups)
    for _ in range(steps):
        r = f(theta)
        finite = torch.isfinite(r)
        w = torch.ones_like(r)
        w[:m] = weights_of(r[:m])
        w = torch.where(finite, w, torch.zeros_like(w))
        r = torch.where(finite, r, torch.zeros_like(r))
        J = torch.autograd.functional.jacobian(f, theta)
        J = torch.where(finite[:, None], J, torch.zeros_like(J))
        A = J.T @ (w[:, None] * J) + 1e-9 * torch.eye(3, dtype=theta.dtype)
        step = -torch.linalg.solve(A, J.T @ (w * r))
        theta = theta + step
        if float(step.abs().max()) < 1e-12:
            break
    return theta


def fit_ground_plane(points: Tensor, sigma: Tensor, ups: Tensor | None = None,
                     up_sigma_deg: float = 5.0, tilt_sigma_deg: tuple[float, float] = (20.0, 5.0),
                     gate: float = 3.0, scale: float = 1.5) -> PlaneFit:
    """The support plane through ``points``, robust to points not on it.

    points: (N, 3) support points in camera coordinates (N >= 1); sigma: (N,) each point's
    relative depth uncertainty (its residual's scale); ups: (M, 3) up directions of bodies
    standing on the plane (unit; M may be 0); up_sigma_deg: their angular noise;
    tilt_sigma_deg: the prior's spread of pitch and of roll about 0 (photos are taken
    looking down by any amount, rarely rolled); gate: the inlier test in
    standard deviations; scale: the robust loss's scale in standard deviations.
    """
    check_shape("points", points, (None, 3))
    check_shape("sigma", sigma, (len(points),))
    if len(points) == 0:
        raise ReconError("fit_ground_plane: no support points; expected at least one")
    if bool((sigma <= 0).any()):
        raise ReconError(f"fit_ground_plane: sigma has a value <= 0 ({sigma.tolist()})")
    dtype = torch.float64
    pts, sg = points.detach().to(dtype), sigma.detach().to(dtype)
    ups = torch.zeros(0, 3, dtype=dtype) if ups is None else ups.detach().to(dtype).reshape(-1, 3)
    up_s = math.radians(up_sigma_deg)
    tilt_s = torch.tensor(tilt_sigma_deg, dtype=dtype).deg2rad()
    theta = _grid_start(pts, sg, ups, up_s, tilt_s, scale)
    theta = _gauss_newton(theta, lambda r: 1.0 / (1.0 + (r / scale) ** 2) ** 2, pts, sg, ups,
                          up_s, tilt_s, IRLS_STEPS)
    n = plane_normal(theta[0], theta[1])
    inliers = (log_residuals(pts, n, theta[2]) / sg).abs() <= gate
    if bool(inliers.any()):  # least squares on the inliers only
        theta = _gauss_newton(theta, lambda r: torch.ones_like(r), pts[inliers], sg[inliers],
                              ups, up_s, tilt_s, IRLS_STEPS)
        n = plane_normal(theta[0], theta[1])
    res = log_residuals(pts, n, theta[2])
    spread = _plane_spread(theta, pts, sg, inliers, ups, up_s, tilt_s)
    inliers = res.abs() <= gate * torch.sqrt(sg ** 2 + spread ** 2)
    plane = Plane(n.to(points.dtype), float(torch.exp(theta[2])))
    return PlaneFit(plane, res.to(points.dtype), inliers, spread.to(points.dtype))


def geman_mcclure(r: Tensor, scale: float) -> Tensor:
    """(...) r^2 / 2 / (1 + (r / scale)^2): quadratic near 0, at most scale^2 / 2."""
    return 0.5 * r ** 2 / (1 + (r / scale) ** 2)


def _grid_start(pts, sg, ups, up_s, tilt_s, scale) -> Tensor:
    """(3,) the grid cell of lowest robust energy, its log height the weighted median."""
    p = torch.arange(*GRID_PITCH, dtype=pts.dtype).deg2rad()
    r = torch.arange(*GRID_ROLL, dtype=pts.dtype).deg2rad()
    P, R = torch.meshgrid(p, r, indexing="ij")
    n = plane_normal(P.reshape(-1), R.reshape(-1))  # (G, 3)
    down = -(n @ pts.T)  # (G, N)
    logd = torch.log(down.clamp(min=1e-9))
    w = torch.where(down > 1e-9, 1.0 / sg ** 2, torch.zeros_like(down))
    w = torch.where(w.sum(-1, keepdim=True) > 0, w, torch.ones_like(w))
    log_h = weighted_median(logd, w)  # (G,)
    res = torch.where(down > 1e-9, (log_h[:, None] - logd) / sg, torch.full_like(down, 1e6))
    energy = geman_mcclure(res, scale).sum(-1)
    if len(ups):
        ang = _angle(ups[None], n[:, None].expand(-1, len(ups), -1)) / up_s
        energy = energy + geman_mcclure(ang, scale).sum(-1)
    energy = energy + 0.5 * ((P.reshape(-1) / tilt_s[0]) ** 2 + (R.reshape(-1) / tilt_s[1]) ** 2)
    best = int(energy.argmin())
    return torch.stack([P.reshape(-1)[best], R.reshape(-1)[best], log_h[best]])


def _plane_spread(theta, pts, sg, inliers, ups, up_s, tilt_s) -> Tensor:
    """(N,) standard deviation of each point's log k due to the plane's own uncertainty:
    g^T C g with C the inverse Gauss-Newton information of the inlier fit, g the gradient of
    the point's log k in theta."""
    def f(t):
        return _residual_vector(t, pts[inliers], sg[inliers], ups, up_s, tilt_s)

    J = torch.autograd.functional.jacobian(f, theta)
    J = torch.where(torch.isfinite(J), J, torch.zeros_like(J))
    C = torch.linalg.inv(J.T @ J + 1e-9 * torch.eye(3, dtype=theta.dtype))
    g = torch.autograd.functional.jacobian(
        lambda t: log_residuals(pts, plane_normal(t[0], t[1]), t[2]), theta)  # (N, 3)
    g = torch.where(torch.isfinite(g), g, torch.zeros_like(g))
    return torch.sqrt(((g @ C) * g).sum(-1).clamp(min=0))


def plane_contact_loss(points: Tensor, plane: Plane, sigma: Tensor) -> Tensor:
    """() sum over support points (N, 3) of (log k / sigma)^2 (N,): each point's relative
    depth change to the plane along its ray, in its own depth uncertainty; differentiable in
    the points (the plane is fixed); a point at or above the horizon is clamped 1e-6 below."""
    check_shape("points", points, (None, 3))
    check_shape("sigma", sigma, (len(points),))
    n = plane.normal.to(points)
    down = -(points @ n)
    r = math.log(plane.height) - torch.log(down.clamp(min=1e-6))
    return ((r / sigma.to(points)) ** 2).sum()


def plane_patch(plane: Plane, centre: Tensor, half: float) -> tuple[Tensor, Tensor]:
    """A square of the plane, 2 * half m on a side, around the foot of ``centre`` (3,) on it,
    for pictures: vertices (4, 3), faces (2, 3) wound to face up."""
    n = plane.normal.double()
    c = centre.double() - plane.heights(centre.double()[None])[0] * n
    a = torch.linalg.cross(n, torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64))
    a = a / a.norm()
    b = torch.linalg.cross(a, n)
    v = torch.stack([c + half * (sa * a + sb * b) for sa, sb in
                     ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    return v, torch.tensor([[0, 2, 1], [0, 3, 2]])
