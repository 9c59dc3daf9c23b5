"""The SimPy model of a cell: ``run_scenario(scenario, route_table, seed) -> RunResult``."""

from fleet.sim.records import (
    AGV_STATES,
    BATTERY_COLUMNS,
    EVENT_COLUMNS,
    INTERVAL_COLUMNS,
    PART_EVENTS,
)
from fleet.sim.result import RunResult, run_scenario

__all__ = [
    "AGV_STATES",
    "BATTERY_COLUMNS",
    "EVENT_COLUMNS",
    "INTERVAL_COLUMNS",
    "PART_EVENTS",
    "RunResult",
    "run_scenario",
]
