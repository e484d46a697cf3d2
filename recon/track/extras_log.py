"""Recording ours' ground plane and contact decisions (one ``log_`` function per concept):
the plane as a see-through square under the instances it placed, each instance's ground
decision, and each decided person-object part contact."""

from __future__ import annotations

import torch

from recon.extras.ground_plane import Plane, plane_patch

PLANE_RGBA = (90, 140, 220, 70)
PLANE_HALF = 3.0  # m: half the side of the square drawn


def log_ground_plane(tracker, stage: str, meta: dict) -> None:
    """The stage record's ``ground_plane`` meta (``recon.optimize.joint.ground_meta``): the
    plane's square around the supports it placed (or below the camera), and the decisions."""
    decisions = meta.get("decisions", {})
    lines = [f"{k}: {v}" for k, v in sorted(decisions.items())]
    if meta.get("normal") is None:
        tracker.log_text(f"stages/{stage}/ground_plane", "no ground plane (no instance judged "
                         "to stand on one)\n" + "\n".join(lines), static=True)
        return
    plane = Plane(torch.tensor(meta["normal"], dtype=torch.float64), float(meta["height"]))
    pitch, roll = meta["pitch_roll"]
    supports = meta.get("supports") or [[0.0, 0.0, 4.0]]
    centre = torch.tensor(supports, dtype=torch.float64).mean(0)
    v, f = plane_patch(plane, centre, PLANE_HALF)
    tracker.log_static_mesh(f"stages/{stage}/ground_plane", v.numpy(), f.numpy(), PLANE_RGBA)
    tracker.log_text(f"stages/{stage}/ground_plane/decisions",
                     f"ground plane: camera {plane.height:.2f} m above it, pitch {pitch:.1f} "
                     f"deg, roll {roll:.1f} deg\n" + "\n".join(lines), static=True)


def log_contacts(tracker, stage: str, contacts: list) -> None:
    """The stage record's ``contacts`` meta: [person, object, body part, object part,
    overlap] per decided contact."""
    text = "\n".join(f"{p} {body} - {o} {part} (box overlap {ov:.2f})"
                     for p, o, body, part, ov in contacts) or "no contact decided"
    tracker.log_text(f"stages/{stage}/contacts", "contacts decided from the image:\n" + text,
                     static=True)
