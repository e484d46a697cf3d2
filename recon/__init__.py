"""Coherent reconstruction of several people and objects from a single image."""

from recon.errors import ReconError

__all__ = ["ReconError"]
__version__ = "0.1.0"
