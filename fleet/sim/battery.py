"""An AGV's battery: its charge as trips, the base load and charging change it.

The charge falls by each trip's planned traction energy when the trip starts and by the base load
over time, and rises while charging at the charge power less the base load. Charges are counted
in kWh; the state of charge (SoC) is the share of the capacity.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fleet.scenario import BatterySpec

J_PER_KWH = 3.6e6


class Battery:
    """The battery of one AGV (mutable simulation state)."""

    def __init__(self, spec: BatterySpec, now_s: float = 0.0) -> None:
        self.spec = spec
        self.charge_kwh = spec.initial_soc * spec.capacity_kwh
        self.updated_s = now_s

    @property
    def soc(self) -> float:
        return self.charge_kwh / self.spec.capacity_kwh

    def drain(self, now_s: float) -> None:
        """Take the base load since the last update."""
        self.charge_kwh -= self.spec.base_power_kw * (now_s - self.updated_s) / 3600.0
        self.updated_s = now_s

    def use(self, energy_j: float, now_s: float) -> None:
        """A trip's traction energy (J), drawn at its start."""
        self.drain(now_s)
        self.charge_kwh -= energy_j / J_PER_KWH

    def needs_charge(self, now_s: float) -> bool:
        self.drain(now_s)
        return self.soc < self.spec.charge_below_soc

    def charge_time_s(self, now_s: float) -> float:
        """Time (s) to charge from now to ``charge_to_soc``."""
        self.drain(now_s)
        missing = self.spec.charge_to_soc * self.spec.capacity_kwh - self.charge_kwh
        net_kw = self.spec.charge_power_kw - self.spec.base_power_kw
        return max(0.0, missing) / net_kw * 3600.0

    def charged(self, now_s: float) -> None:
        """A charge has ended at ``now_s``: the battery holds ``charge_to_soc``."""
        self.charge_kwh = self.spec.charge_to_soc * self.spec.capacity_kwh
        self.updated_s = now_s
