"""Passing positions along a lattice path: spacing on straights, denser in turns, lead
positions next to the ends (the positions added where a spline strays from the path are
:func:`planner.search.passing_points.insert_arc`'s)."""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from planner.search.lattice import LatticePath


def seed_points(
    path: LatticePath,
    spacing_m: float = 4.0,
    max_turn_rad: float = 0.5,
    lead_m: float = 2.0,
    leads: int = 1,
) -> NDArray[np.float64]:
    """Passing positions (m+1, 2) along ``path`` for :func:`planner.timing.min_time.solve_min_time`.

    Start and goal, the path positions ``lead_m``, 2 ``lead_m``, ... (``leads`` of them) after the
    start and before the goal (lead points: the rest-to-rest spline leaves and meets the headings
    only through nearby points), and in between a position every ``spacing_m`` of arc length on
    straights, or sooner once the heading has turned by ``max_turn_rad`` (denser in turns); none
    closer than ``spacing_m / 3`` to the next fixed one.
    """
    p = path.poses
    return np.asarray(
        p[_seed_indices(path, spacing_m, max_turn_rad, lead_m, leads), :2], dtype=float
    )


def _seed_indices(
    path: LatticePath, spacing_m: float, max_turn_rad: float, lead_m: float, leads: int
) -> list[int]:
    """Indices of the path samples :func:`seed_points` keeps, increasing."""
    if spacing_m <= 0.0 or max_turn_rad <= 0.0 or lead_m < 0.0 or leads < 1:
        raise ValueError("spacing_m and max_turn_rad must be positive, lead_m non-negative")
    p, arc = path.poses, path.arc_m
    last = p.shape[0] - 1
    total = float(arc[-1])
    lead = min(lead_m, total / (2.0 * leads + 1.0))
    marks = [k * lead for k in range(1, leads + 1)] if lead > 0.0 else []
    fixed = sorted(
        {0, last}
        # Nearest samples (summed arc lengths land a rounding error either side of a mark).
        | {int(np.argmin(np.abs(arc - a))) for a in marks}
        | {int(np.argmin(np.abs(arc - (total - a)))) for a in marks}
    )
    keep = [fixed[0]]
    for a, b in itertools.pairwise(fixed):
        for j in range(a + 1, b):
            k = keep[-1]
            if arc[j] - arc[k] >= spacing_m or abs(p[j, 2] - p[k, 2]) >= max_turn_rad:
                if arc[b] - arc[j] >= spacing_m / 3.0:
                    keep.append(j)
        keep.append(b)
    return sorted(set(keep))


def seed_arcs(
    path: LatticePath,
    spacing_m: float = 4.0,
    max_turn_rad: float = 0.5,
    lead_m: float = 2.0,
    leads: int = 1,
) -> NDArray[np.float64]:
    """Arc lengths (m) of the :func:`seed_points` positions along ``path`` (increasing)."""
    keep = _seed_indices(path, spacing_m, max_turn_rad, lead_m, leads)
    return np.asarray(path.arc_m[keep], dtype=float)
