"""Geometry prepared for the figures: footprint polygons along a trajectory.

The footprint is :class:`planner.geometry.collision.Footprint` (the very rectangle the collision
checks
use), placed at the CG and turned by the body heading ψ; where ψ is undefined (at rest) the path
direction θ is used, as the collision checks do.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.geometry.collision import Footprint

if TYPE_CHECKING:
    from planner.vehicle.dynamics import DynamicsSamples
    from planner.vehicle.parameters import Vehicle


def footprint_polygons(
    vehicle: Vehicle, x: ArrayLike, y: ArrayLike, psi: ArrayLike
) -> NDArray[np.float64]:
    """Footprint corners (n, 4, 2) (m) at CG positions x, y (n,) (m) and body headings psi (rad)."""
    return Footprint.of(vehicle).corners(x, y, psi)


def body_heading(samples: DynamicsSamples) -> NDArray[np.float64]:
    """Body heading ψ (n,) (rad), falling back to the path direction θ where ψ is not finite."""
    psi = np.asarray(samples.psi, dtype=float)
    return np.where(np.isfinite(psi), psi, np.asarray(samples.theta, dtype=float))


def footprints_along(
    samples: DynamicsSamples, vehicle: Vehicle, spacing_m: float = 3.0
) -> NDArray[np.float64]:
    """Footprints (k, 4, 2) (m) about every ``spacing_m`` of travel, first and last pose included.

    Parameters
    ----------
    samples : DynamicsSamples
        Dense samples along a trajectory (x, y in m; psi, theta in rad).
    vehicle : Vehicle
        Gives the body rectangle.
    spacing_m : float
        Travel between drawn footprints (m), positive.
    """
    if spacing_m <= 0.0:
        raise ValueError(f"spacing_m must be positive, got {spacing_m}")
    x = np.asarray(samples.x, dtype=float)
    y = np.asarray(samples.y, dtype=float)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    marks = np.arange(0.0, travelled[-1], spacing_m)
    index = np.unique(np.concatenate([np.searchsorted(travelled, marks), [len(x) - 1]]))
    psi = body_heading(samples)
    return footprint_polygons(vehicle, x[index], y[index], psi[index])
