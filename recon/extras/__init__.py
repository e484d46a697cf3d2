"""Ours' extras that live outside a stage's own code, one module per extra, named for it:

- ``ground_plane``: a support plane fitted robustly to the support points of the instances
  that stand on it, and the ray-plane depths that place them (``ground_support`` decides who
  stands on it and moves them);
- ``contact_evidence``: person-object contact decided from the image (2D part boxes, the
  occluder subsets), and the robust part-to-part contact loss.
"""
