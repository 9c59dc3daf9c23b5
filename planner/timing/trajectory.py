"""Piecewise-cubic trajectories through passing positions (the paper's section 2.1).

A trajectory of m intervals passes through the positions p_0 … p_m. Interval j is a cubic in its own
local time τ ∈ [0, t_j]: x_j(τ) = a + bτ + dτ² + eτ³, and the same for y. Positions, velocities and
accelerations are continuous at every passing position and the velocity is zero at both ends: with
the interval times given this is a clamped cubic spline in x and in y over the knot times, found
from one tridiagonal system for the knot velocities (O(m)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.linalg import solve_banded

from planner.errors import TrajectoryInputError

#: Consecutive passing points closer than this (m) are treated as coincident.
COINCIDENT_TOLERANCE_M = 1e-6

# Gauss-Legendre nodes and weights on [0, 1] for the arc-length integral.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_GL_NODES = 0.5 * (_GL_NODES + 1.0)
_GL_WEIGHTS = 0.5 * _GL_WEIGHTS
_GL_PIECES = 4


def _as_points(points: npt.ArrayLike) -> NDArray[np.float64]:
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryInputError(f"passing points: not an array of numbers ({exc})") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise TrajectoryInputError(f"passing points: expected shape (m+1, 2), got {p.shape}")
    if p.shape[0] < 2:
        raise TrajectoryInputError(
            f"passing points: need at least 2 (start and goal), got {p.shape[0]}"
        )
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryInputError(f"passing point {i} is not finite: ({p[i, 0]}, {p[i, 1]})")
    gaps = np.hypot(*np.diff(p, axis=0).T)
    close = np.flatnonzero(gaps < COINCIDENT_TOLERANCE_M)
    if close.size:
        i = int(close[0])
        raise TrajectoryInputError(
            f"passing points {i} and {i + 1} coincide at ({p[i, 0]}, {p[i, 1]})"
        )
    return p


def _as_durations(durations: npt.ArrayLike, m: int) -> NDArray[np.float64]:
    try:
        h = np.array(durations, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryInputError(f"interval times: not an array of numbers ({exc})") from None
    if h.shape != (m,):
        raise TrajectoryInputError(
            f"interval times: expected shape ({m},) for {m + 1} passing points, got {h.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(h) | (h <= 0.0))
    if bad.size:
        j = int(bad[0])
        raise TrajectoryInputError(
            f"interval time {j} must be a positive finite number of seconds, got {h[j]}"
        )
    return h


def knot_velocities(p: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """Velocities (m+1, 2) at the knots of the clamped spline (zero at both ends); for a stack
    of point sets (k, m+1, 2) with the same times, all of them (k, m+1, 2) in one banded solve
    (the matrix depends on the times only; each column's result is the one it has alone)."""
    stack = p if p.ndim == 3 else p[None]
    k, n, _ = stack.shape
    m = n - 1
    v = np.zeros_like(stack)
    if m == 1:
        return v if p.ndim == 3 else v[0]
    slope = np.diff(stack, axis=1) / h[None, :, None]  # (k, m, 2)
    # Interior knot i = 1..m-1: h_i v_{i-1} + 2 (h_{i-1} + h_i) v_i + h_{i-1} v_{i+1}
    #                          = 3 (h_i s_{i-1} + h_{i-1} s_i)
    rhs = 3.0 * (h[None, 1:, None] * slope[:, :-1] + h[None, :-1, None] * slope[:, 1:])
    ab = np.zeros((3, m - 1))
    ab[0, 1:] = h[:-2]  # super-diagonal: coefficient of v_{i+1} in row i is h_{i-1}
    ab[1, :] = 2.0 * (h[:-1] + h[1:])
    ab[2, :-1] = h[2:]  # sub-diagonal: coefficient of v_{i-1} in row i is h_i
    cols = rhs.transpose(1, 0, 2).reshape(m - 1, 2 * k)
    v[:, 1:-1] = solve_banded((1, 1), ab, cols).reshape(m - 1, k, 2).transpose(1, 0, 2)
    return v if p.ndim == 3 else v[0]


def _freeze(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A C2 piecewise-cubic trajectory, rest to rest.

    Attributes
    ----------
    points : ndarray, shape (m+1, 2)
        Passing positions (m), start first, goal last.
    durations : ndarray, shape (m,)
        Interval times t_j (s).
    coeffs_x, coeffs_y : ndarray, shape (m, 4)
        [a, b, d, e] of x_j(τ) = a + bτ + dτ² + eτ³ (and y) in local time τ ∈ [0, t_j].
    """

    points: NDArray[np.float64]
    durations: NDArray[np.float64]
    coeffs_x: NDArray[np.float64]
    coeffs_y: NDArray[np.float64]

    def __post_init__(self) -> None:
        p = _as_points(self.points)
        m = p.shape[0] - 1
        h = _as_durations(self.durations, m)
        cx = np.array(self.coeffs_x, dtype=float)
        cy = np.array(self.coeffs_y, dtype=float)
        for name, c in (("coeffs_x", cx), ("coeffs_y", cy)):
            if c.shape != (m, 4):
                raise TrajectoryInputError(f"{name}: expected shape ({m}, 4), got {c.shape}")
            if not np.isfinite(c).all():
                raise TrajectoryInputError(f"{name}: coefficients must be finite")
        object.__setattr__(self, "points", _freeze(p))
        object.__setattr__(self, "durations", _freeze(h))
        object.__setattr__(self, "coeffs_x", _freeze(cx))
        object.__setattr__(self, "coeffs_y", _freeze(cy))

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_points(cls, points: npt.ArrayLike, durations: npt.ArrayLike) -> Trajectory:
        """The clamped cubic spline through ``points`` with interval times ``durations``.

        Parameters
        ----------
        points : array_like, shape (m+1, 2)
            Passing positions (m); consecutive points must differ.
        durations : array_like, shape (m,)
            Positive interval times (s).

        Raises
        ------
        TrajectoryInputError
            Wrong shapes, fewer than 2 points, non-finite values, coincident consecutive points,
            non-positive interval times.
        """
        p = _as_points(points)
        h = _as_durations(durations, p.shape[0] - 1)
        v = knot_velocities(p, h)
        dp = np.diff(p, axis=0)
        hh = h[:, None]
        slope = dp / hh
        a = p[:-1]
        b = v[:-1]
        d = (3.0 * slope - 2.0 * v[:-1] - v[1:]) / hh
        e = (v[:-1] + v[1:] - 2.0 * slope) / hh**2
        coeffs = np.stack([a, b, d, e], axis=1)  # (m, 4, 2)
        return cls(p, h, coeffs[:, :, 0], coeffs[:, :, 1])

    @classmethod
    def from_json_intervals(
        cls, points: npt.ArrayLike, intervals: list[dict[str, Any]]
    ) -> Trajectory:
        """Rebuild from the trajectory JSON's ``passing_points`` and ``intervals``.

        The coefficients are taken as given (not re-solved); each interval must start at its
        passing point and end at the next one (within 1e-6 m).
        """
        p = _as_points(points)
        m = p.shape[0] - 1
        if not isinstance(intervals, list) or len(intervals) != m:
            n = len(intervals) if isinstance(intervals, list) else type(intervals).__name__
            raise TrajectoryInputError(f"intervals: expected a list of {m} intervals, got {n}")
        try:
            h = [float(iv["duration"]) for iv in intervals]
            cx = [[float(c) for c in iv["x"]] for iv in intervals]
            cy = [[float(c) for c in iv["y"]] for iv in intervals]
        except (KeyError, TypeError, ValueError) as exc:
            raise TrajectoryInputError(
                f"intervals: each needs 'duration', 'x' [a, b, d, e] and 'y' ({exc!r})"
            ) from None
        traj = cls(p, np.array(h), np.array(cx), np.array(cy))
        ends = traj.evaluate(traj.knot_times)
        err = np.hypot(*(ends - traj.points).T)
        worst = int(np.argmax(err))
        if err[worst] > 1e-6:
            raise TrajectoryInputError(
                f"intervals: the trajectory misses passing point {worst} by {err[worst]:.3g} m"
            )
        return traj

    def to_json_intervals(self) -> list[dict[str, Any]]:
        """``[{"duration": t_j, "x": [a, b, d, e], "y": [a, b, d, e]}, ...]`` (plain floats)."""
        return [
            {
                "duration": float(self.durations[j]),
                "x": [float(c) for c in self.coeffs_x[j]],
                "y": [float(c) for c in self.coeffs_y[j]],
            }
            for j in range(self.n_intervals)
        ]

    # --- basic properties ---------------------------------------------------------------------
    @property
    def n_intervals(self) -> int:
        """Number of intervals m."""
        return int(self.durations.size)

    @property
    def total_time(self) -> float:
        """Sum of the interval times (s)."""
        return float(self.knot_times[-1])

    @cached_property
    def knot_times(self) -> NDArray[np.float64]:
        """Global times (s) of the passing positions, shape (m+1,), from 0 to total_time."""
        return _freeze(np.concatenate(([0.0], np.cumsum(self.durations))))

    # --- evaluation ---------------------------------------------------------------------------
    def _locate(self, t: npt.ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        tt = np.asarray(t, dtype=float)
        if tt.ndim != 1:
            tt = np.atleast_1d(tt).ravel()
        total = self.total_time
        slack = 1e-9 * max(1.0, total)
        if tt.size and (not np.isfinite(tt).all() or tt.min() < -slack or tt.max() > total + slack):
            raise TrajectoryInputError(
                f"evaluation times must lie in [0, {total}] s, got [{tt.min()}, {tt.max()}]"
            )
        knots = self.knot_times
        j = np.searchsorted(knots, tt, side="right") - 1
        j = np.clip(j, 0, self.n_intervals - 1)
        tau = np.clip(tt - knots[j], 0.0, self.durations[j])
        return j, tau

    @cached_property
    def _coeffs(self) -> NDArray[np.float64]:
        """Coefficients as one contiguous array, shape (2, 4, m): [axis, power, interval]."""
        return _freeze(np.ascontiguousarray(np.stack([self.coeffs_x.T, self.coeffs_y.T])))

    def _evaluate(self, t: npt.ArrayLike, orders: tuple[int, ...]) -> NDArray[np.float64]:
        """Derivatives of the given orders at ``t``, shape (len(orders), n, 2)."""
        j, tau = self._locate(t)
        out = np.empty((len(orders), tau.size, 2))
        for axis in range(2):
            a, b, d, e = (np.take(self._coeffs[axis, k], j) for k in range(4))
            for i, k in enumerate(orders):
                if k == 0:
                    out[i, :, axis] = a + tau * (b + tau * (d + tau * e))
                elif k == 1:
                    out[i, :, axis] = b + tau * (2.0 * d + 3.0 * e * tau)
                elif k == 2:
                    out[i, :, axis] = 2.0 * d + 6.0 * e * tau
                else:
                    out[i, :, axis] = 6.0 * e
        return out

    def evaluate(self, t: npt.ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Position or one of its time derivatives at global times ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Global times (s) in [0, total_time]. At a knot the later interval is used (all
            quantities but the third derivative are continuous there).
        derivative : int
            0 position (m), 1 velocity (m/s), 2 acceleration (m/s²), 3 jerk (m/s³).

        Returns
        -------
        ndarray, shape (n, 2)
        """
        if derivative not in (0, 1, 2, 3):
            raise TrajectoryInputError(f"derivative must be 0, 1, 2 or 3, got {derivative!r}")
        out: NDArray[np.float64] = self._evaluate(t, (derivative,))[0]
        return out

    def derivatives(
        self, t: npt.ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position, velocity, acceleration and jerk at ``t`` (each (n, 2)), located once."""
        out = self._evaluate(t, (0, 1, 2, 3))
        return out[0], out[1], out[2], out[3]

    # --- sampling and length ------------------------------------------------------------------
    def max_interval_speeds(self) -> NDArray[np.float64]:
        """Exact maximum speed (m/s) over each interval, shape (m,).

        Speed² is a quartic in τ; its maximum lies at an interval end or at a real root of
        d(V²)/dτ / 2 = v·a = 18 e² τ³ + 18 d·e τ² + (4 d² + 6 b·e) τ + 2 b·d, a cubic (dot products
        over x and y). The real parts of all its roots, clipped to [0, t_j], are candidates.
        """
        c = self._coeffs  # (2, 4, m)
        b, d, e = c[:, 1], c[:, 2], c[:, 3]  # (2, m) each
        cubic = np.stack(
            [
                18.0 * np.sum(e * e, axis=0),
                18.0 * np.sum(d * e, axis=0),
                np.sum(4.0 * d * d + 6.0 * b * e, axis=0),
                2.0 * np.sum(b * d, axis=0),
            ],
            axis=1,
        )  # (m, 4), highest power first
        h = self.durations
        m = h.size
        roots = np.zeros((m, 3))
        lead = cubic[:, 0]
        scale = np.max(np.abs(cubic), axis=1)
        full = lead > 1e-12 * scale
        if full.any():
            p = cubic[full, 1:] / lead[full, None]
            companion = np.zeros((p.shape[0], 3, 3))
            companion[:, 0, :] = -p
            companion[:, 1, 0] = 1.0
            companion[:, 2, 1] = 1.0
            roots[full] = np.linalg.eigvals(companion).real
        for j in np.flatnonzero(~full):  # e = 0 on both axes: at most a quadratic
            if np.any(cubic[j, 1:]):
                r = np.real(np.roots(np.trim_zeros(cubic[j, 1:], "f")))
                roots[j, : r.size] = r
        tau = np.concatenate([np.zeros((m, 1)), h[:, None], roots], axis=1)  # (m, 5)
        tau = np.clip(tau, 0.0, h[:, None])
        vx = b[0][:, None] + tau * (2.0 * d[0][:, None] + 3.0 * e[0][:, None] * tau)
        vy = b[1][:, None] + tau * (2.0 * d[1][:, None] + 3.0 * e[1][:, None] * tau)
        out: NDArray[np.float64] = np.max(np.hypot(vx, vy), axis=1)
        return out

    def dense_times(self, spacing_m: float = 0.01) -> NDArray[np.float64]:
        """Sample times no more than ``spacing_m`` of travel apart, every knot time included.

        Each interval is sampled uniformly in time with a step dt such that (maximum speed on the
        interval) · dt ≤ spacing_m, so consecutive samples are at most ``spacing_m`` apart along
        the path (and hence in the plane).

        Returns
        -------
        ndarray, shape (n,)
            Increasing times (s) from 0 to total_time.
        """
        if not (math.isfinite(spacing_m) and spacing_m > 0.0):
            raise TrajectoryInputError(f"spacing_m must be positive, got {spacing_m}")
        vmax = self.max_interval_speeds()
        counts = np.maximum(1, np.ceil(vmax * self.durations / spacing_m).astype(int))
        knots = self.knot_times
        # every interval's samples at once, in the same arithmetic as knot + h · i / count
        j = np.repeat(np.arange(self.n_intervals), counts)
        i = np.arange(j.size) - np.repeat(np.cumsum(counts) - counts, counts)
        inner = knots[j] + self.durations[j] * i / counts[j]
        return np.concatenate([inner, knots[-1:]])

    def length(self) -> float:
        """Path length (m): the integral of the speed, by composite Gauss-Legendre quadrature."""
        frac = (np.arange(_GL_PIECES)[:, None] + _GL_NODES[None, :]).ravel() / _GL_PIECES
        w = np.tile(_GL_WEIGHTS, _GL_PIECES) / _GL_PIECES
        h = self.durations
        t = (self.knot_times[:-1, None] + h[:, None] * frac[None, :]).ravel()
        speed = np.hypot(*self.evaluate(t, 1).T).reshape(h.size, frac.size)
        return float(np.sum(h * (speed @ w)))
