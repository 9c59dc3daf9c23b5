"""Dubins curves: the shortest forward-only paths of bounded curvature between two poses.

A Dubins path (Dubins 1957; closed forms after Shkel & Lumelsky 2001) is one of six words of at
most three segments, each a left arc (``L``), a straight (``S``) or a right arc (``R``) of radius
``radius_m``: LSL, RSR, LSR, RSL, RLR, LRL. Every candidate word is integrated from the start pose
and kept only if it ends at the goal pose, so a degenerate closed form can never return a wrong
curve.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TWO_PI = 2.0 * math.pi

_MIN_SEGMENT_M = 1e-6  # segments shorter than this (m) are not sampled
Pose3 = tuple[float, float, float]


def _mod(a: float) -> float:
    m = a % TWO_PI
    return 0.0 if m > TWO_PI - 1e-9 else m


@dataclass(frozen=True)
class DubinsPath:
    """A Dubins path.

    Attributes
    ----------
    start : (x, y, theta)
        Start pose (m, m, rad).
    word : str
        Three letters of ``"LSR"``, one per segment.
    segments_m : (float, float, float)
        Length of each segment (m); some may be zero.
    radius_m : float
        Turning radius of the arcs (m).
    """

    start: Pose3
    word: str
    segments_m: tuple[float, float, float]
    radius_m: float

    @property
    def length_m(self) -> float:
        """Total length (m)."""
        return float(sum(self.segments_m))

    def sample(self, step_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Poses at most ``step_m`` apart, both ends included.

        Returns
        -------
        poses : ndarray, shape (n, 3)
            x, y (m) and path heading (rad, unwrapped from the start heading).
        curvature : ndarray, shape (n,)
            Signed curvature of the segment each pose lies on (1/m, left positive).
        """
        x, y, th = self.start
        out: list[NDArray[np.float64]] = [np.array([[x, y, th]])]
        curv: list[NDArray[np.float64]] = [np.zeros(1)]
        for poses, k in self.segment_samples(step_m):
            out.append(poses)
            curv.append(np.full(poses.shape[0], k))
            if len(curv) == 2:
                curv[0][0] = k  # the start takes the first segment's curvature
        return np.vstack(out), np.concatenate(curv)

    def segment_samples(self, step_m: float) -> Iterator[tuple[NDArray[np.float64], float]]:
        """The rows of :meth:`sample` after the start, one segment at a time, as they come.

        Yields the poses (n, 3) of each sampled segment, start excluded and end included, and
        its curvature (1/m); segments of at most 1e-6 m are skipped.
        """
        x, y, th = self.start
        for letter, seg in zip(self.word, self.segments_m, strict=True):
            if seg <= _MIN_SEGMENT_M:  # a rounding-error arc would give the end its curvature
                continue
            k = _curvature(letter, self.radius_m)
            n = max(1, math.ceil(seg / step_m))
            poses = advance(x, y, th, k, _linspace(seg / n, seg, n))
            yield poses, k
            x, y, th = (float(v) for v in poses[-1])

    def end(self) -> Pose3:
        """The pose at the end of the path, integrated in closed form."""
        return _end_pose(self.start, self.word, self.segments_m, self.radius_m)


def _end_pose(
    start: Pose3, word: str, segments_m: tuple[float, float, float], radius_m: float
) -> Pose3:
    """The pose after driving ``word``'s segments (m) from ``start``, in closed form."""
    x, y, th = start
    for letter, seg in zip(word, segments_m, strict=True):
        k = _curvature(letter, radius_m)
        if k == 0.0:
            x, y = x + seg * math.cos(th), y + seg * math.sin(th)
        else:
            th1 = th + k * seg
            x, y = (
                x + (math.sin(th1) - math.sin(th)) / k,
                y - (math.cos(th1) - math.cos(th)) / k,
            )
            th = th1
    return x, y, th


def _candidates(
    start: Pose3, goal: Pose3, radius_m: float
) -> tuple[list[tuple[str, float, float, float]], float]:
    """The words (word, t, p, q) of the normalised problem, and the end-pose tolerance (m)."""
    if radius_m <= 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius_m
    phi = math.atan2(dy, dx) if d > 0.0 else 0.0
    a, b = _mod(start[2] - phi), _mod(goal[2] - phi)
    return _words(d, a, b), 1e-6 * max(1.0, radius_m)


def _reaches(end: Pose3, goal: Pose3, tol_m: float) -> bool:
    """Whether a word's end pose is the goal (a word whose closed form misses it is invalid)."""
    dth = (end[2] - goal[2] + math.pi) % TWO_PI - math.pi
    return math.hypot(end[0] - goal[0], end[1] - goal[1]) < tol_m and abs(dth) < 1e-6


def _linspace(start: float, stop: float, num: int) -> NDArray[np.float64]:
    """``np.linspace(start, stop, num)`` for floats, the same arithmetic with less overhead."""
    y = np.arange(num, dtype=float)
    delta = stop - start
    if num > 1:
        step = delta / (num - 1)
        if step == 0.0:
            y /= num - 1
            y *= delta
        else:
            y *= step
    else:
        y *= delta
    y += start
    if num > 1:
        y[-1] = stop
    return y


def _curvature(letter: str, radius_m: float) -> float:
    if letter == "S":
        return 0.0
    return 1.0 / radius_m if letter == "L" else -1.0 / radius_m


def advance(
    x: float, y: float, theta: float, curvature: float, s: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Poses (n, 3) after driving arc lengths ``s`` (n,) (m) at constant ``curvature`` (1/m)."""
    s = np.asarray(s, dtype=float).reshape(-1)
    out = np.empty((s.shape[0], 3))
    if abs(curvature) < 1e-12:
        out[:, 0] = x + s * math.cos(theta)
        out[:, 1] = y + s * math.sin(theta)
        out[:, 2] = theta
        return out
    th = out[:, 2]
    np.multiply(curvature, s, out=th)
    th += theta  # theta + curvature * s, the same rounding
    r = 1.0 / curvature
    out[:, 0] = x + r * (np.sin(th) - math.sin(theta))
    out[:, 1] = y - r * (np.cos(th) - math.cos(theta))
    return out


def _words(d: float, a: float, b: float) -> list[tuple[str, float, float, float]]:
    """Normalised (radius 1) candidates (word, t, p, q) for distance d and angles a, b."""
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out: list[tuple[str, float, float, float]] = []
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= -1e-9:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod(-a + tmp), math.sqrt(max(p2, 0.0)), _mod(b - tmp)))
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= -1e-9:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod(a - tmp), math.sqrt(max(p2, 0.0)), _mod(-b + tmp)))
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= -1e-9:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod(-a + tmp), p, _mod(-_mod(b) + tmp)))
    p2 = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= -1e-9:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod(a - tmp), p, _mod(b - tmp)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append(("RLR", t, p, _mod(a - b - t + p)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(-a + math.atan2(-ca + cb, d + sa - sb) + p / 2.0)
        out.append(("LRL", t, p, _mod(b - a - t + p)))
    return out


def dubins_paths(start: Pose3, goal: Pose3, radius_m: float) -> list[DubinsPath]:
    """Every valid Dubins path from ``start`` to ``goal``, shortest first.

    Parameters
    ----------
    start, goal : (x, y, theta)
        Poses (m, m, rad).
    radius_m : float
        Turning radius (m), positive.
    """
    words, tol = _candidates(start, goal, radius_m)
    paths = []
    for word, t, p, q in words:
        path = DubinsPath(
            start=(float(start[0]), float(start[1]), float(start[2])),
            word=word,
            segments_m=(t * radius_m, p * radius_m, q * radius_m),
            radius_m=radius_m,
        )
        if _reaches(path.end(), goal, tol):
            paths.append(path)
    return sorted(paths, key=lambda pth: pth.length_m)


def _shortest_valid(
    start: Pose3, goal: Pose3, radius_m: float
) -> tuple[float, str, float, float, float] | None:
    """Length, word and normalised (t, p, q) of the shortest valid word, or None if none is.

    The same arithmetic as :func:`dubins_paths` (bit for bit: the same candidates, the same
    closed-form end pose test, the length summed as ``sum(segments_m)``), but only the
    candidates up to the first valid one in length order are integrated.
    """
    words, tol = _candidates(start, goal, radius_m)
    origin = (float(start[0]), float(start[1]), float(start[2]))
    cands = []
    for word, t, p, q in words:
        segs = (t * radius_m, p * radius_m, q * radius_m)
        cands.append((float(segs[0] + segs[1] + segs[2]), word, segs, t, p, q))
    cands.sort(key=lambda c: c[0])  # stable, as the sort of dubins_paths
    for length, word, segs, t, p, q in cands:
        if _reaches(_end_pose(origin, word, segs, radius_m), goal, tol):
            return length, word, t, p, q
    return None


def length_upper_bound(start: Pose3, goal: Pose3, radius_m: float) -> float:
    """An upper bound (m) of the shortest Dubins length: the shortest of the CSC paths.

    LSL and RSR always exist (outer tangents), LSR and RSL when the circles are apart (inner
    tangents), and none is shorter than the shortest path. Geometric closed forms (circle
    centres, tangent directions): a few operations. Widened by a relative 1e-9 and 1e-6 radii
    against rounding.
    """
    x, y, th = start
    gx, gy, gth = goal
    r = radius_m
    s0, c0, s1, c1 = math.sin(th), math.cos(th), math.sin(gth), math.cos(gth)
    best = math.inf
    for side in (1.0, -1.0):  # left circles (LSL), then right ones (RSR)
        dx = (gx - side * r * s1) - (x - side * r * s0)
        dy = (gy + side * r * c1) - (y + side * r * c0)
        gap = math.hypot(dx, dy)
        if gap > 0.0:
            tangent = math.atan2(dy, dx)
            turns = _mod((tangent - th) * side) + _mod((gth - tangent) * side)
        else:
            turns = _mod((gth - th) * side)
        best = min(best, r * turns + gap)
    for side in (1.0, -1.0):  # LSR (left start circle, right goal circle), then RSL
        dx = (gx + side * r * s1) - (x - side * r * s0)
        dy = (gy - side * r * c1) - (y + side * r * c0)
        gap2 = dx * dx + dy * dy - 4.0 * r * r
        if gap2 <= 0.0:
            continue  # the circles overlap: no inner tangent
        straight = math.sqrt(gap2)
        psi = math.atan2(dy, dx) + side * math.atan2(2.0 * r, straight)
        turns = _mod((psi - th) * side) + _mod((psi - gth) * side)
        best = min(best, r * turns + straight)
    # _mod drops turns of less than 1e-9 rad short of a full circle (as _words does).
    return best * (1.0 + 1e-9) + 1e-6 * max(1.0, r)


def shortest_length(start: Pose3, goal: Pose3, radius_m: float) -> float:
    """Length (m) of the shortest Dubins path, equal to ``dubins_paths(...)[0].length_m``.

    Raises ``ArithmeticError`` where :func:`dubins_paths` would return no path (never seen).
    """
    best = _shortest_valid(start, goal, radius_m)
    if best is None:  # pragma: no cover - some word always exists; kept as a guard
        raise ArithmeticError("no Dubins word connects the poses")
    return best[0]


def shortest_or_none(start: Pose3, goal: Pose3, radius_m: float) -> DubinsPath | None:
    """``dubins_paths(start, goal, radius_m)[0]`` (None if empty), integrating fewer words."""
    best = _shortest_valid(start, goal, radius_m)
    if best is None:  # pragma: no cover - some word always exists; kept as a guard
        return None
    _, word, t, p, q = best
    return DubinsPath(
        start=(float(start[0]), float(start[1]), float(start[2])),
        word=word,
        segments_m=(t * radius_m, p * radius_m, q * radius_m),
        radius_m=radius_m,
    )


def shortest_dubins(start: Pose3, goal: Pose3, radius_m: float) -> DubinsPath:
    """The shortest Dubins path from ``start`` to ``goal`` with turning radius ``radius_m``."""
    path = shortest_or_none(start, goal, radius_m)
    if path is None:  # pragma: no cover - some word always exists; kept as a guard
        raise ArithmeticError("no Dubins word connects the poses")
    return path
