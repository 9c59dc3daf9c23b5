"""KPIs of a run, computed from its event log and AGV intervals over the window after warm-up.

Every KPI is a float in a flat ``dict`` (``nan`` when there is nothing to measure); names,
units, labels and formats are in :mod:`fleet.kpi_registry` (names with a ``.NAME`` suffix exist
once per machine, part type or AGV state).

- ``throughput_per_h``: parts leaving the cell per hour after warm-up (and per part type).
- ``lead_time_mean_s`` / ``_p95_s``: release to exit, parts that exit after warm-up.
- ``wait_mean_s`` / ``_p95_s`` / ``_max_s``: request to pickup (the AGV starts loading), requests
  raised after warm-up and picked up before the horizon; ``requests_unserved`` counts the others.
- ``agv_state_share.STATE``: share of AGV time in each state (mean over AGVs);
  ``agv_utilisation``: share not idle and not parking.
- ``empty_travel_share``: empty over all travel time with or to a job (parking excluded).
- ``machine_utilisation.M`` / ``machine_blocked.M`` / ``machine_down.M``: share of time processing
  / holding a finished part because the output buffer is full / broken down (time down counts as
  down only, not as processing or blocked); ``input_queue_mean.M`` / ``output_queue_mean.M``: time
  averages of the buffer contents; ``requests_waiting_mean``: time average of waiting requests;
  ``requests_waiting_growth_per_h``: its trend (second half's mean minus the first half's, over
  half the window, in requests per hour; near 0 in steady state, positive when the queues grow).
- ``battery_charges``: charges begun in the window (all AGVs); ``battery_soc_min``: the lowest
  state of charge of any AGV over the whole run (nan without batteries; from the simulator).
- ``traction_power_mean_kw``: traction energy of the trips started after warm-up (each trip's
  route energy from the planner) per hour, summed over the fleet, as a mean power;
  ``traction_energy_per_part_kj``: the same energy per part that left the cell. Both nan with the
  constant-speed travel model (no forces).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fleet.errors import FleetError
from fleet.kpi_registry import REGISTRY, kpi_label, kpi_unit
from fleet.sim.records import AGV_STATES

__all__ = ["KPI_UNITS", "compute_kpis", "energy_kpis", "kpi_frame", "kpi_unit"]

if TYPE_CHECKING:
    import pandas as pd

    from fleet.routes import RouteTable
    from fleet.scenario import Scenario

KPI_UNITS: dict[str, str] = {name: info.unit for name, info in REGISTRY.items()}
"""Unit of each KPI (base name), from :mod:`fleet.kpi_registry`."""

BUSY_STATES = ("travel_empty", "loading", "travel_loaded", "unloading", "blocked")


def _overlap(
    starts: npt.NDArray[np.float64], ends: npt.NDArray[np.float64], lo: float, hi: float
) -> float:
    """Total length (s) of the intervals [start, end] inside [lo, hi]; nan ends run to hi."""
    if len(starts) == 0:
        return 0.0
    e = np.where(np.isnan(ends), hi, ends)
    return float(np.clip(np.minimum(e, hi) - np.maximum(starts, lo), 0.0, None).sum())


def _overlap_with(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    other_starts: npt.NDArray[np.float64],
    other_ends: npt.NDArray[np.float64],
    lo: float,
    hi: float,
) -> float:
    """Total length (s) inside [lo, hi] common to two sets of disjoint intervals (nan ends: hi)."""
    if len(starts) == 0 or len(other_starts) == 0:
        return 0.0
    e = np.minimum(np.where(np.isnan(ends), hi, ends), hi)
    s = np.maximum(starts, lo)
    oe = np.minimum(np.where(np.isnan(other_ends), hi, other_ends), hi)
    os_ = np.maximum(other_starts, lo)
    if len(s) < len(os_):  # loop over the smaller set (memory stays linear)
        s, e, os_, oe = os_, oe, s, e
    pieces = (
        np.clip(np.minimum(e, b) - np.maximum(s, a), 0.0, None).sum()
        for a, b in zip(os_, oe, strict=True)
    )
    return float(sum(pieces))


def _pair(
    t: npt.NDArray[np.float64],
    keys: npt.NDArray[np.object_],
    start: npt.NDArray[np.bool_],
    end: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Pair the k-th ``start`` event of each key with its k-th ``end`` event (log in time order).

    Returns the start times and the end times (nan when not ended), in the order of the starts.
    """
    ends: dict[object, list[float]] = {}
    for i in np.flatnonzero(end):
        ends.setdefault(keys[i], []).append(float(t[i]))
    seen: dict[object, int] = {}
    idx = np.flatnonzero(start)
    out = np.full(len(idx), np.nan)
    for j, i in enumerate(idx):
        k = keys[i]
        c = seen.get(k, 0)
        seen[k] = c + 1
        lst = ends.get(k)
        if lst is not None and c < len(lst):
            out[j] = lst[c]
    return t[idx], out


def compute_kpis(
    scenario: Scenario, events: pd.DataFrame, intervals: pd.DataFrame
) -> dict[str, float]:
    """All KPIs of one run (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario run (horizon, warm-up, machines).
    events, intervals : DataFrame
        The run's ``events`` and ``agv_intervals`` (contract columns), events in time order.
    """
    spec = scenario.spec
    lo, hi = float(spec.warmup_s), float(spec.horizon_s)
    span = hi - lo
    if not span > 0.0:  # the scenario's validation refuses it; a spec changed without it may not
        raise FleetError(
            f"{scenario.name}: warmup_s ({lo:g} s) must be shorter than horizon_s ({hi:g} s)"
        )
    k: dict[str, float] = {}
    is_part = events["kind"].to_numpy(dtype=object) == "part"
    t = events["time_s"].to_numpy(dtype=float)[is_part]
    ev = events["event"].to_numpy(dtype=object)[is_part]
    station = events["station"].to_numpy(dtype=object)[is_part]
    pid = events["part_id"].to_numpy(dtype=object)[is_part]
    rid = events["request_id"].to_numpy(dtype=object)[is_part]
    ptype = events["part_type"].to_numpy(dtype=object)[is_part]
    is_ev = {
        name: ev == name
        for name in ("release", "exit", "request", "pickup", "deliver", "start", "finish", "output")
    }

    # throughput and lead time
    exits = is_ev["exit"] & (t >= lo)
    rel_t = t[is_ev["release"]]
    released = dict(zip(pid[is_ev["release"]], rel_t, strict=True))
    k["parts_released"] = float(((rel_t >= lo) & (rel_t <= hi)).sum())
    k["parts_exited"] = float(exits.sum())
    k["throughput_per_h"] = float(exits.sum()) / span * 3600.0
    for name in sorted(spec.part_types):
        k[f"throughput_per_h.{name}"] = float((exits & (ptype == name)).sum()) / span * 3600.0
    lead = t[exits] - np.array([released[p] for p in pid[exits]], dtype=float)
    k["lead_time_mean_s"] = float(np.mean(lead)) if len(lead) else math.nan
    k["lead_time_p95_s"] = float(np.percentile(lead, 95)) if len(lead) else math.nan

    # request waiting (request -> pickup)
    r_start, r_end = _pair(t, rid, is_ev["request"], is_ev["pickup"])
    in_window = r_start >= lo
    served = in_window & ~np.isnan(r_end)
    wait = r_end[served] - r_start[served]
    k["requests"] = float(in_window.sum())
    k["requests_unserved"] = float((in_window & np.isnan(r_end)).sum())
    k["wait_mean_s"] = float(np.mean(wait)) if len(wait) else math.nan
    k["wait_p95_s"] = float(np.percentile(wait, 95)) if len(wait) else math.nan
    k["wait_max_s"] = float(np.max(wait)) if len(wait) else math.nan
    k["requests_waiting_mean"] = _overlap(r_start, r_end, lo, hi) / span
    # A backlog that grows without bound has no steady state: the slope of the waiting requests,
    # estimated as (mean over the second half - mean over the first half) / half the window
    # (exact for a linear trend), is what the study and compare warnings test.
    mid = 0.5 * (lo + hi)
    first, second = _overlap(r_start, r_end, lo, mid), _overlap(r_start, r_end, mid, hi)
    k["requests_waiting_growth_per_h"] = (second - first) / (0.5 * span) / (0.5 * span / 3600.0)

    # AGV states
    n_agv = max(1, len(scenario.agvs()))
    starts = intervals["start_s"].to_numpy(dtype=float)
    ends = intervals["end_s"].to_numpy(dtype=float)
    states = intervals["state"].to_numpy(dtype=object)
    share = {}
    for state in AGV_STATES:
        sel = states == state
        share[state] = _overlap(starts[sel], ends[sel], lo, hi) / (span * n_agv)
        k[f"agv_state_share.{state}"] = share[state]
    k["agv_utilisation"] = sum(share[s] for s in BUSY_STATES)
    k["battery_charges"] = float(((states == "charging") & (starts >= lo) & (starts < hi)).sum())
    travel = share["travel_empty"] + share["travel_loaded"]
    k["empty_travel_share"] = share["travel_empty"] / travel if travel > 0 else math.nan

    # machines
    is_machine = events["kind"].to_numpy(dtype=object) == "machine"
    m_t = events["time_s"].to_numpy(dtype=float)[is_machine]
    m_ev = events["event"].to_numpy(dtype=object)[is_machine]
    m_name = events["state"].to_numpy(dtype=object)[is_machine]
    for name in sorted(spec.machines):
        m = spec.machines[name]
        at_in = station == m.input_station
        at_out = station == m.pickup_station
        mine = m_name == name
        d_s, d_e = _pair(m_t, m_name, mine & (m_ev == "down"), mine & (m_ev == "up"))
        k[f"machine_down.{name}"] = _overlap(d_s, d_e, lo, hi) / span
        s_, e_ = _pair(t, pid, is_ev["start"] & at_in, is_ev["finish"] & at_in)
        busy = _overlap(s_, e_, lo, hi) - _overlap_with(s_, e_, d_s, d_e, lo, hi)
        k[f"machine_utilisation.{name}"] = busy / span
        s_, e_ = _pair(t, pid, is_ev["finish"] & at_in, is_ev["output"] & at_out)
        held = _overlap(s_, e_, lo, hi) - _overlap_with(s_, e_, d_s, d_e, lo, hi)
        k[f"machine_blocked.{name}"] = held / span
        s_, e_ = _pair(t, pid, is_ev["deliver"] & at_in, is_ev["start"] & at_in)
        k[f"input_queue_mean.{name}"] = _overlap(s_, e_, lo, hi) / span
        s_, e_ = _pair(t, pid, is_ev["output"] & at_out, is_ev["pickup"] & at_out)
        k[f"output_queue_mean.{name}"] = _overlap(s_, e_, lo, hi) / span
    return {name: float(value) for name, value in k.items()}


TRAVEL_STATES = ("travel_empty", "travel_loaded", "parking")


def energy_kpis(
    scenario: Scenario, intervals: pd.DataFrame, routes: RouteTable, parts_exited: float
) -> dict[str, float]:
    """Traction energy KPIs from the trips of the run and the route table's energies (J).

    Parameters
    ----------
    scenario : Scenario
    intervals : DataFrame
        The run's ``agv_intervals``.
    routes : RouteTable
        Gives each trip's traction energy (nan with the constant-speed model).
    parts_exited : float
        Parts that left the cell after warm-up.
    """
    lo, hi = float(scenario.spec.warmup_s), float(scenario.spec.horizon_s)
    vtype = {a.name: a.vehicle_type for a in scenario.agvs()}
    energy = {
        (r.spec.vehicle_type, r.spec.from_station, r.spec.to_station, r.spec.payload_kg): r.energy_j
        for r in routes.routes
    }
    total = 0.0
    cols = ["agv", "state", "start_s", "from_station", "to_station", "payload_kg"]
    for agv, state, start, a, b, payload in intervals[cols].itertuples(index=False):
        if state in TRAVEL_STATES and lo <= start <= hi and a != b:
            total += energy[(vtype[agv], a, b, float(payload))]
    span_h = (hi - lo) / 3600.0
    return {
        "traction_power_mean_kw": total / span_h / 3.6e6,
        "traction_energy_per_part_kj": total / parts_exited / 1e3 if parts_exited else math.nan,
    }


def kpi_frame(kpis: dict[str, float]) -> pd.DataFrame:
    """KPIs as a table: columns ``kpi, value, unit, label`` (:mod:`fleet.kpi_registry`)."""
    import pandas as pd

    return pd.DataFrame(
        {
            "kpi": list(kpis),
            "value": [float(v) for v in kpis.values()],
            "unit": [kpi_unit(n) for n in kpis],
            "label": [kpi_label(n) for n in kpis],
        }
    )
