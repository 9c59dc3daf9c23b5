"""One simulation run: :func:`run_scenario` and its :class:`RunResult`."""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fleet.sim.model import CellModel

if TYPE_CHECKING:
    import pandas as pd

    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.traffic import TrafficRecord


@dataclass(frozen=True)
class RunResult:
    """The records and KPIs of one run.

    Attributes
    ----------
    events : DataFrame
        One row per AGV state change and per part event; columns
        :data:`fleet.sim.records.EVENT_COLUMNS`.
    agv_intervals : DataFrame
        One row per AGV state interval; columns :data:`fleet.sim.records.INTERVAL_COLUMNS`.
    kpis : dict[str, float]
        See :mod:`fleet.metrics`.
    seed : int
        The run's seed.
    n_requests : int
        Transport requests raised over the whole horizon.
    n_events : int
        Rows of the event log (AGV state changes and part events).
    wall_time_s : float
        Wall time of the simulation proper (s), records and KPIs excluded.
    traffic : TrafficRecord or None
        The waits of traffic management (:mod:`fleet.traffic`); None when it was off.
    battery : DataFrame or None
        With batteries: ``time_s, agv, soc`` samples, linear in time between them
        (:data:`fleet.sim.records.BATTERY_COLUMNS`); None without.
    """

    events: pd.DataFrame
    agv_intervals: pd.DataFrame
    kpis: dict[str, float]
    seed: int
    n_requests: int
    n_events: int
    wall_time_s: float
    traffic: TrafficRecord | None = None
    battery: pd.DataFrame | None = None

    def kpi_table(self) -> pd.DataFrame:
        """KPIs as a table: columns ``kpi, value, unit``."""
        from fleet.metrics import kpi_frame

        return kpi_frame(self.kpis)


def run_scenario(
    scenario: Scenario,
    route_table: RouteTable,
    seed: int | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Simulate a scenario to its horizon.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    route_table : RouteTable
        Travel times of every route it needs (:func:`fleet.routes.build_route_table`).
    seed : int, optional
        Seed of the run (default: the scenario's ``seed``); the same seed gives identical results.
    progress : callable, optional
        Called with the simulated time (s) reached, 50 times over the horizon.
    """
    from fleet.limits import check_seed
    from fleet.metrics import compute_kpis, energy_kpis

    seed = scenario.spec.seed if seed is None else check_seed(seed)
    started = time.perf_counter()
    model = CellModel(scenario, route_table, seed)
    # What exists before the run (the route table, the model, compiled kernels' types) lives
    # through it: the collector need not trace it in every full collection of the run.
    gc.freeze()
    try:
        recorder = model.run(scenario.spec.horizon_s, progress)
    finally:
        gc.unfreeze()
    wall = time.perf_counter() - started
    events, intervals = recorder.frames()
    kpis = compute_kpis(scenario, events, intervals)
    kpis.update(energy_kpis(scenario, intervals, route_table, kpis["parts_exited"]))
    battery = recorder.battery_frame() if scenario.spec.fleet.battery is not None else None
    # The charge is linear between samples, so its lowest value over the run is a sample's.
    kpis["battery_soc_min"] = float(battery["soc"].min()) if battery is not None else math.nan
    traffic = model.traffic.record() if model.traffic is not None else None
    if traffic is not None:
        from fleet.traffic.kpis import traffic_kpis

        spec = scenario.spec
        names = [a.name for a in model.agvs]
        kpis.update(traffic_kpis(traffic, intervals, names, spec.warmup_s, spec.horizon_s))
    return RunResult(
        events=events,
        agv_intervals=intervals,
        kpis=kpis,
        seed=seed,
        n_requests=len(model.requests),
        n_events=len(recorder.events),
        wall_time_s=wall,
        traffic=traffic,
        battery=battery,
    )
