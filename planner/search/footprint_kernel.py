"""The distance grid's footprint tests as one compiled loop (numba).

:meth:`planner.search.clearance_grid.ClearanceGrid.collides` decides most poses from the distance
grid: the disc cover clears the surely free ones, a disc centre surely too close is a sure hit,
the perimeter's bounds settle most of the rest both ways, and what is left goes to the exact
polygon test. A lattice expansion asks this of a few dozen poses at a time, where each of the
forty-odd numpy calls of a vectorised version costs microseconds whatever its size (0.26 ms a
call, measured). Here the same arithmetic, in the same order of operations (so every verdict is
the vectorised one's), runs pose by pose in one compiled call, stopping at a pose's first sure
answer and skipping the poses of a group already hit.

Compiled once per machine (``cache=True`` keeps the machine code beside this file).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True, nogil=True)
def _cell(
    px: float, py: float, x0: float, y0: float, cell_m: float, nx: int, ny: int
) -> int:  # pragma: no cover - compiled
    ix = int(np.rint((px - x0) / cell_m))
    iy = int(np.rint((py - y0) / cell_m))
    ix = min(max(ix, 0), nx - 1)
    iy = min(max(iy, 0), ny - 1)
    return iy * nx + ix


@njit(cache=True, nogil=True)
def classify_poses(
    poses: NDArray[np.float64],
    psi: NDArray[np.float64],
    clear: NDArray[np.float64],
    group: NDArray[np.intp],
    n_groups: int,
    bounds: NDArray[np.float64],
    grid: NDArray[np.float64],
    nx: int,
    ny: int,
    cell_m: float,
    dist_err: float,
    dist_up: float,
    disc_offsets: NDArray[np.float64],
    disc_radius: float,
    perim_u: NDArray[np.float64],
    perim_v: NDArray[np.float64],
    perim_half_gap: float,
    anchors: NDArray[np.float64],
    front: float,
    rear: float,
    half_width: float,
) -> tuple[NDArray[np.bool_], NDArray[np.intp]]:  # pragma: no cover - compiled
    """Whether each group (n_groups,) surely hits, and the poses left to the exact test (the
    unsure ones of groups not hit, increasing).

    Parameters as the vectorised test's: poses (n, 3+: CG x, y), body headings, clearance per
    pose (n,) or one (1,), group per pose (n,) or none (0,: each pose its own group), floor
    bounds (x0, y0, x1, y1), the distance grid (flat; its lower bounds are it minus
    ``dist_err``), its shape and cell size, its error bounds, the disc cover, the perimeter
    samples (body frame) and half their spacing, the anchors of the obstacles that fit inside
    the rectangle, and the rectangle's extents from the CG.
    """
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    n = poses.shape[0]
    hit = np.zeros(n_groups, dtype=np.bool_)
    left = np.empty(n, dtype=np.intp)  # the unsure poses, in order
    n_left = 0
    both = dist_err + dist_up
    tol = 1e-6
    x, y = poses[:, 0], poses[:, 1]
    for i in range(n):
        gi = group[i] if group.shape[0] else i
        if hit[gi]:
            continue
        c, s = np.cos(psi[i]), np.sin(psi[i])
        need = clear[i] if clear.shape[0] > 1 else clear[0]
        reach = disc_radius + need
        unsure = False
        sure = False
        for k in range(disc_offsets.shape[0]):
            px = x[i] + disc_offsets[k] * c
            py = y[i] + disc_offsets[k] * s
            edge = min(min(px - x0, x1 - px), min(py - y0, y1 - py))
            d = min(grid[_cell(px, py, x0, y0, cell_m, nx, ny)] - dist_err, edge)
            if d < reach:
                unsure = True
            if d + both < need - 1e-9:
                sure = True
                break
        if not unsure:
            continue
        if sure:
            hit[gi] = True
            continue
        # the perimeter's bounds, both ways
        free = True
        for k in range(perim_u.shape[0]):
            u, v = perim_u[k], perim_v[k]
            px = x[i] + c * u - s * v
            py = y[i] + s * u + c * v
            g = grid[_cell(px, py, x0, y0, cell_m, nx, ny)]
            edge = min(min(px - x0, x1 - px), min(py - y0, y1 - py))
            if min(g + dist_up, edge) < need - 1e-9:
                sure = True
                break
            if free and not min(g - dist_err, edge) >= need + perim_half_gap + 1e-9:
                free = False
        if sure:
            hit[gi] = True
            continue
        if free:
            for a in range(anchors.shape[0]):
                ax = anchors[a, 0] - x[i]
                ay = anchors[a, 1] - y[i]
                along = ax * c + ay * s
                across = ay * c - ax * s
                if (
                    along >= -rear - tol
                    and along <= front + tol
                    and abs(across) <= half_width + tol
                ):
                    free = False
                    break
        if not free:
            left[n_left] = i
            n_left += 1
    # (a group hit by a later pose needs no exact test of its earlier unsure ones)
    k = 0
    for i in left[:n_left]:
        if not hit[group[i] if group.shape[0] else i]:
            left[k] = i
            k += 1
    return hit, left[:k]
