"""Ours' collision ramp (extra ``collision_ramp``): continuation on the collision terms, whose
weight grows geometrically from 1x (first iteration) to ``factor``x (last), so instances may
first pass each other to reach the observed depth order, then are pushed apart."""

from __future__ import annotations


def collision_factor(factor: float, iteration: int, iterations: int) -> float:
    """The collision terms' multiplier at ``iteration`` of ``iterations`` (1 when off)."""
    if factor == 1.0 or iterations < 2:
        return 1.0
    return factor ** (iteration / (iterations - 1))
