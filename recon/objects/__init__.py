"""Procedural exemplar meshes of PHOSA's eight object categories, with part labels, contact
body parts, size ranges and scale priors.

    from recon.objects import load_library
    lib = load_library()
    bike = lib.get("bicycle/road")
    bike.vertices, bike.faces, bike.parts["seat"], bike.part_anchors["seat"]

Object frame: camera axes (x right, y down, z forward), origin at the bounding-box centre,
upright on a ground plane at ``ground_y`` (the largest y); see ``recon.objects.exemplar``.
Rest orientations:

- bicycle, motorcycle: standing on both wheels, front wheel at +x, the right (drive or
  exhaust) side toward -z, so a default placement shows the side view.
- bench: long side along x, a sitter faces -z, backrest (if any) at +z.
- laptop: open on the ground, display facing -z, hinge at +z.
- skateboard, surfboard: flat, deck up (-y), nose at +x; wheels or fins touch the ground.
- bat: horizontal along x, knob and handle at -x.
- tennis_racket: long axis x, handle at -x, string face toward -z (as held up to be seen).
"""

from recon.categories import BODY_PARTS
from recon.objects.exemplar import Exemplar, ScalePrior
from recon.objects.library import CATALOGUE, ObjectLibrary, build_library, load_library

__all__ = ["BODY_PARTS", "CATALOGUE", "Exemplar", "ObjectLibrary", "ScalePrior",
           "build_library", "load_library"]
