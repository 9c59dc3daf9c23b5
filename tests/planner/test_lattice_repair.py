"""Collision repair of lattice routes (:func:`planner.search.passing_points.insert_arc`): which
lattice path positions are added (hand-computed)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.search.lattice import LatticePath
from planner.search.passing_points import insert_arc


def _repaired(
    path: LatticePath, points: NDArray[np.float64], xy: tuple[float, float]
) -> NDArray[np.float64] | None:
    """Passing positions after a hit at ``xy``: the interval of the hit (on this straight path,
    the one whose stretch holds the hit's x) gets the path position the repair adds."""
    arcs = points[:, 0] - points[0, 0]  # positions on the straight y = 1 from x = 0
    interval = int(np.clip(np.searchsorted(arcs, xy[0], side="right") - 1, 0, len(arcs) - 2))
    more = insert_arc(path, arcs, interval, xy)
    if more is None:
        return None
    return np.column_stack([np.interp(more, path.arc_m, path.poses[:, 0]), np.ones(more.size)])


def _straight_path(length_m: float = 8.0, step_m: float = 0.25) -> LatticePath:
    s = np.arange(0.0, length_m + 1e-9, step_m)
    poses = np.column_stack([s, np.full(s.size, 1.0), np.zeros(s.size)])
    return LatticePath(
        poses=poses, curvature=np.zeros(s.size), arc_m=s, expansions=0, compute_time_s=0.0
    )


def test_the_nearest_path_position_is_inserted_in_arc_order() -> None:
    path = _straight_path()
    points = np.array([[0.0, 1.0], [4.0, 1.0], [8.0, 1.0]])
    out = _repaired(path, points, (6.1, 1.3))
    assert out is not None
    np.testing.assert_allclose(out, [[0.0, 1.0], [4.0, 1.0], [6.0, 1.0], [8.0, 1.0]])


def test_a_hit_next_to_a_passing_position_halves_both_intervals_beside_it() -> None:
    path = _straight_path()
    points = np.array([[0.0, 1.0], [2.0, 1.0], [6.0, 1.0], [8.0, 1.0]])
    # Nearest path position (2.0, 1) is a passing position: halfway points at arcs 1 and 4.
    out = _repaired(path, points, (2.05, 0.8))
    assert out is not None
    np.testing.assert_allclose(
        out, [[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [4.0, 1.0], [6.0, 1.0], [8.0, 1.0]]
    )


def test_nothing_is_added_where_the_intervals_are_already_short() -> None:
    path = _straight_path(1.0, 0.05)
    points = np.array([[0.0, 1.0], [0.5, 1.0], [1.0, 1.0]])
    assert _repaired(path, points, (0.5, 1.0)) is None
