"""People from the human-mesh regressors people use, as ``recon-humans/1`` entries.

``read_people(path, fmt, camera, smpl_model=None)`` -> (humans, body model name):

- ``recon``: this project's own ``recon-humans/1`` file (anny parameters), read as is;
- SMPL-family output (``romp``, ``bev``, ``hmr2``, ``frankmocap``, ``eft``,
  ``multihmr-smplx``) with ``smpl_model`` (the user's SMPL / SMPL-X file): the same
  parameters on body model ``smplx``, placed exactly (``convert.smpl_humans``);
- the same output without model files: anny fitted to the file's 3-D joints and their
  pixels (``convert.anny_humans``; needs the joints the file saves);
- ``multihmr-anny``: Multi-HMR's anny output, converted to this project's anny rig.

Each reader follows the regressor's own camera (its assumed focal length is kept in each
person's ``extra.f_assumed``) and moves the people to ``camera``, the photo's: the pelvis
keeps its pixel and the depth scales by f_photo / f_assumed. Bad input raises one ReconError
naming the file, the field, the value and what was expected.
"""

from __future__ import annotations

from pathlib import Path

import torch

from recon.errors import ReconError, input_error
from recon.inputs.humans_json import HumanInit, read_humans
from recon.scene import Camera

FORMATS = ("romp", "bev", "hmr2", "frankmocap", "eft", "multihmr-anny", "multihmr-smplx",
           "recon")


def read_smpl_family(path: Path, fmt: str, camera: Camera):
    """The SMPL-family reader for ``fmt`` (``people.SmplPeople``)."""
    w, h = camera.width, camera.height
    if fmt in ("romp", "bev"):
        from recon.inputs.regressors.romp import read_romp

        return read_romp(path, fmt, w, h)
    if fmt == "hmr2":
        from recon.inputs.regressors.hmr2 import read_hmr2

        return read_hmr2(path, w, h)
    if fmt == "frankmocap":
        from recon.inputs.regressors.frankmocap import read_frankmocap

        return read_frankmocap(path, camera)
    if fmt == "eft":
        from recon.inputs.regressors.frankmocap import read_eft

        return read_eft(path, camera)
    from recon.inputs.regressors.multihmr import read_multihmr_smplx

    return read_multihmr_smplx(path, w, h)


def read_people(path: str | Path, fmt: str, camera: Camera, *,
                smpl_model: str | Path | None = None,
                device: str | torch.device = "cpu") -> tuple[list[HumanInit], str]:
    """The people of a regressor's output file as HumanInit in ``camera`` (the photo's),
    with the body model they are for ("anny" or "smplx")."""
    path = Path(path)
    if fmt not in FORMATS:
        raise input_error(path, "format", fmt, "one of " + ", ".join(FORMATS))
    if fmt == "recon":
        humans, header = read_humans(path)
        size = header.get("image") or {}
        if size and (size.get("width"), size.get("height")) != (camera.width, camera.height):
            raise input_error(path, "image", size, f"width {camera.width} and height "
                              f"{camera.height} (the photo)")
        if not humans:
            raise input_error(path, "humans", [], "at least one person")
        return humans, str(header.get("body_model") or "anny")
    if fmt == "multihmr-anny":
        from recon.inputs.regressors.multihmr import read_multihmr_anny

        return read_multihmr_anny(path, camera, device=device), "anny"
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a {fmt} output file")
    people = read_smpl_family(path, fmt, camera)
    from recon.inputs.regressors.convert import anny_humans, smpl_humans

    if smpl_model is not None:
        return smpl_humans(people, smpl_model, camera, device=device), "smplx"
    return anny_humans(people, camera, device=device), "anny"
