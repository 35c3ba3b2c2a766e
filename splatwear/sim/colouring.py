"""Greedy graph colouring of two-particle constraints, for a deterministic Gauss–Seidel order.

Constraints of one colour share no particle, so they can be projected in parallel (one launch
per colour on CUDA) or in any order, with the same result as projecting them one after the other.
"""

from __future__ import annotations

import numpy as np

__all__ = ["colour_pairs"]


def colour_pairs(pairs: np.ndarray, num_particles: int) -> np.ndarray:
    """Colour of each constraint (E,) int64, such that no two constraints of a colour share a particle.

    ``pairs`` (E,2) int particle indices. Greedy in input order: each constraint takes the
    smallest colour used by neither of its particles (at most 2·max_degree − 1 colours).
    Deterministic: the same input always gives the same colours.
    """
    pairs = np.asarray(pairs, dtype=np.int64)
    used = [0] * num_particles  # bitmask of colours touching each particle
    colours = np.empty(len(pairs), dtype=np.int64)
    for k, (i, j) in enumerate(pairs.tolist()):
        taken = used[i] | used[j]
        colour = (~taken & (taken + 1)).bit_length() - 1  # lowest zero bit
        colours[k] = colour
        bit = 1 << colour
        used[i] |= bit
        used[j] |= bit
    return colours
