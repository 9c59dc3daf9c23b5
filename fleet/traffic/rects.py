"""A footprint at many poses, prepared once for many pairwise intersection tests.

:func:`fleet.traffic.spacetime.footprints_intersect` computes the cosines, sines and rectangle
centres of both poses of every pair it tests. The tests between the coarse samples of two routes
(:mod:`fleet.traffic.offsets`) pair each sample with dozens of the other's, so
:class:`Rects` computes them once per sample and :func:`rects_intersect` gathers them per pair:
the same arithmetic, in the same order, so the same answers bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.geometry.collision import Footprint


@dataclass(frozen=True, eq=False)
class Rects:
    """Footprint ``footprint`` at poses (n, 3: x, y, ψ): rectangle centres, cos ψ and sin ψ."""

    footprint: Footprint
    cx: NDArray[np.float64]  # (n,) centre x (m)
    cy: NDArray[np.float64]  # (n,) centre y (m)
    cos: NDArray[np.float64]  # (n,)
    sin: NDArray[np.float64]  # (n,)

    @classmethod
    def of(cls, footprint: Footprint, poses: NDArray[np.float64]) -> Rects:
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        off = footprint.center_offset_m
        return cls(footprint, poses[:, 0] + off * c, poses[:, 1] + off * s, c, s)


def rects_intersect(
    a: Rects, ia: NDArray[np.intp], b: Rects, ib: NDArray[np.intp]
) -> NDArray[np.bool_]:
    """Whether rectangle ``a[ia[k]]`` meets ``b[ib[k]]`` for each k (touching counts).

    Separating axes, as :func:`fleet.traffic.spacetime.footprints_intersect` (its arithmetic).
    """
    cxa, sya, cxb, syb = a.cos[ia], a.sin[ia], b.cos[ib], b.sin[ib]
    dx = b.cx[ib] - a.cx[ia]
    dy = b.cy[ib] - a.cy[ia]
    return rectangles_meet(a.footprint, b.footprint, dx, dy, cxa, sya, cxb, syb)


@dataclass(frozen=True, eq=False)
class Rect:
    """Footprint ``footprint`` at one pose, as plain floats (a test of one pair costs no array)."""

    footprint: Footprint
    cx: float
    cy: float
    cos: float
    sin: float

    @classmethod
    def at(cls, footprint: Footprint, pose: tuple[float, float, float]) -> Rect:
        # The cosine and sine from numpy on a one-pose array, as footprints_intersect has them.
        r = Rects.of(footprint, np.array([pose], dtype=float))
        return cls(footprint, float(r.cx[0]), float(r.cy[0]), float(r.cos[0]), float(r.sin[0]))


def rect_meets(a: Rect, b: Rect) -> bool:
    """Whether the two rectangles meet (touching counts): :func:`rects_intersect` on one pair."""
    cxa, sya, cxb, syb = a.cos, a.sin, b.cos, b.sin
    dx = b.cx - a.cx
    dy = b.cy - a.cy
    c = abs(cxa * cxb + sya * syb)
    s = abs(cxa * syb - sya * cxb)
    fa, fb = a.footprint, b.footprint
    la, wa, lb, wb = fa.half_length_m, fa.half_width_m, fb.half_length_m, fb.half_width_m
    return not (
        abs(dx * cxa + dy * sya) > la + lb * c + wb * s
        or abs(dy * cxa - dx * sya) > wa + lb * s + wb * c
        or abs(dx * cxb + dy * syb) > lb + la * c + wa * s
        or abs(dy * cxb - dx * syb) > wb + la * s + wa * c
    )


def rectangles_meet(
    fa: Footprint,
    fb: Footprint,
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    cxa: NDArray[np.float64],
    sya: NDArray[np.float64],
    cxb: NDArray[np.float64],
    syb: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """The separating-axis test of rectangles ``fa`` and ``fb`` whose centres are ``dx``, ``dy``
    apart (b's minus a's, m) at headings with cosines and sines ``cxa``, ``sya``, ``cxb``, ``syb``
    (touching counts as meeting)."""
    c = np.abs(cxa * cxb + sya * syb)  # |cos Δψ|
    s = np.abs(cxa * syb - sya * cxb)  # |sin Δψ|
    la, wa, lb, wb = fa.half_length_m, fa.half_width_m, fb.half_length_m, fb.half_width_m
    sep = np.abs(dx * cxa + dy * sya) > la + lb * c + wb * s
    sep |= np.abs(dy * cxa - dx * sya) > wa + lb * s + wb * c
    sep |= np.abs(dx * cxb + dy * syb) > lb + la * c + wa * s
    sep |= np.abs(dy * cxb - dx * syb) > wb + la * s + wa * c
    out: NDArray[np.bool_] = ~sep
    return out
