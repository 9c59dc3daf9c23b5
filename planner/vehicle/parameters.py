"""Vehicle parameters of the single-track model (docs/model.md), frozen and checked when built.

Defaults are the paper's RBK robot; the values docs/model.md marks as assumptions (yaw inertia,
cornering
stiffness, friction and rolling coefficients, steering limit, wheel radius, rear overhang, maximum
payload) are documented there and can be overridden like any other parameter.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from planner.errors import VehicleError

GRAVITY_MPS2 = 9.81

# Parameters that must be strictly positive, and those that may be zero.
_POSITIVE = (
    "mass_kg",
    "length_m",
    "width_m",
    "wheelbase_m",
    "cg_to_front_axle_m",
    "cg_to_rear_axle_m",
    "cg_to_rear_end_m",
    "cg_height_m",
    "yaw_inertia_kgm2",
    "cornering_stiffness_n_per_rad",
    "friction_coefficient",
    "max_steering_angle_rad",
    "max_speed_mps",
    "max_drive_force_n",
    "drive_power_w",
    "wheel_radius_m",
)
_NON_NEGATIVE = ("payload_kg", "max_payload_kg", "rolling_resistance_coefficient")


@dataclass(frozen=True)
class Vehicle:
    """A car-like AGV: rear-wheel drive, front-wheel steering, linear tires.

    All values in SI units. ``payload_kg`` is the mass carried on this trip; it sits at the centre
    of gravity and scales the yaw inertia with the total mass.
    """

    name: str = "rbk"
    mass_kg: float = 690.0
    payload_kg: float = 0.0
    max_payload_kg: float = 500.0
    length_m: float = 2.66
    width_m: float = 1.23
    wheelbase_m: float = 1.65
    cg_to_front_axle_m: float = 1.10
    cg_to_rear_axle_m: float = 0.55
    cg_to_rear_end_m: float = 1.055
    cg_height_m: float = 0.50
    yaw_inertia_kgm2: float = 494.0
    cornering_stiffness_n_per_rad: float = 30000.0
    friction_coefficient: float = 0.7
    rolling_resistance_coefficient: float = 0.015
    max_steering_angle_rad: float = 0.52
    max_speed_mps: float = 8.89
    max_drive_force_n: float = 1361.0
    drive_power_w: float = 3300.0
    brake_share_front: float = 0.6
    wheel_radius_m: float = 0.28

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                if not isinstance(self.name, str) or not self.name:
                    raise VehicleError("name: must be a non-empty string")
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise VehicleError(f"{f.name}: must be a number, got {value!r}")
            if not math.isfinite(value):
                raise VehicleError(f"{f.name}: must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for key in _POSITIVE:
            if getattr(self, key) <= 0.0:
                raise VehicleError(f"{key}: must be positive, got {getattr(self, key)!r}")
        for key in _NON_NEGATIVE:
            if getattr(self, key) < 0.0:
                raise VehicleError(f"{key}: must not be negative, got {getattr(self, key)!r}")
        if not 0.0 <= self.brake_share_front <= 1.0:
            raise VehicleError(
                f"brake_share_front: must lie in [0, 1], got {self.brake_share_front}"
            )
        axle_sum = self.cg_to_front_axle_m + self.cg_to_rear_axle_m
        if abs(axle_sum - self.wheelbase_m) > 1e-6 * max(1.0, self.wheelbase_m):
            raise VehicleError(
                f"wheelbase_m: {self.wheelbase_m} must equal cg_to_front_axle_m + "
                f"cg_to_rear_axle_m = {axle_sum}"
            )
        if self.cg_to_rear_end_m >= self.length_m:
            raise VehicleError(
                f"cg_to_rear_end_m: {self.cg_to_rear_end_m} must be less than "
                f"length_m {self.length_m}"
            )
        if self.max_steering_angle_rad >= math.pi / 2:
            raise VehicleError("max_steering_angle_rad: must be below pi/2")
        if self.payload_kg > self.max_payload_kg:
            raise VehicleError(
                f"payload_kg: {self.payload_kg} kg is above max_payload_kg "
                f"{self.max_payload_kg} kg of vehicle '{self.name}'"
            )

    # --- derived quantities -------------------------------------------------------------------
    @property
    def total_mass_kg(self) -> float:
        """Empty mass plus payload (kg)."""
        return self.mass_kg + self.payload_kg

    @property
    def total_yaw_inertia_kgm2(self) -> float:
        """Yaw inertia about the CG, scaled with the total mass (payload at the CG)."""
        return self.yaw_inertia_kgm2 * self.total_mass_kg / self.mass_kg

    @property
    def critical_speed_mps(self) -> float:
        """Speed at which the oversteering linear model becomes singular (inf if understeering)."""
        diff = self.cg_to_front_axle_m - self.cg_to_rear_axle_m
        if diff <= 0.0:
            return math.inf
        return math.sqrt(
            self.wheelbase_m**2 * self.cornering_stiffness_n_per_rad / (self.total_mass_kg * diff)
        )

    @property
    def base_speed_mps(self) -> float:
        """Speed where the constant-force part of the motor curve meets the constant-power part."""
        return self.drive_power_w / self.max_drive_force_n

    def max_drive_force(self, speed: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Drive force limit F_max(V) = min(max_drive_force_n, drive_power_w / V) (N)."""
        v = np.abs(np.asarray(speed, dtype=float))
        with np.errstate(divide="ignore"):
            return np.minimum(self.max_drive_force_n, self.drive_power_w / v)

    # --- construction helpers -----------------------------------------------------------------
    def with_payload(self, payload_kg: float) -> Vehicle:
        """The same vehicle carrying ``payload_kg`` (checked against ``max_payload_kg``)."""
        return replace(self, payload_kg=payload_kg)

    def to_dict(self) -> dict[str, Any]:
        """Every parameter by its docs/model.md name (the trajectory JSON's ``vehicle`` object)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str | None = None) -> Vehicle:
        """Build from a mapping of docs/model.md names; an unknown key is an error naming it."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise VehicleError(f"{unknown[0]}: unknown vehicle parameter (known: {sorted(known)})")
        values = dict(data)
        if name is not None:
            values.setdefault("name", name)
        return cls(**values)


def rbk() -> Vehicle:
    """The paper's RBK robot with docs/model.md's assumed defaults, empty."""
    return Vehicle()
