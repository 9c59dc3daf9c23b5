"""Traffic KPIs of a run, and the traffic factor of a study (throughput with traffic over without).

KPIs of one run (after warm-up; names with a ``.AGV`` suffix exist once per AGV):

- ``traffic_trips``: trips started after warm-up (a trip driven as legs between holding points
  counts once).
- ``traffic_delayed_share``: share of those trips that waited for a conflict-free departure, at
  their start or on the way.
- ``traffic_delay_mean_s``: mean wait of the delayed trips (s, all their waits; nan when none
  waited).
- ``traffic_holds``: stops on the way: waits at a holding point that ended after warm-up.
- ``traffic_blocked_s.AGV``: time the AGV waited for traffic after warm-up (s).
- ``traffic_blocked_share``: mean over AGVs of that time over the measured window.
- ``traffic_cycles``: waits ended by leaving in the order that broke a cycle of waits.
- ``traffic_forced``: departures without a conflict-free slot (should be 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from fleet.traffic.manager import TRAVEL_STATES

if TYPE_CHECKING:
    import pandas as pd

    from fleet.traffic.manager import TrafficRecord

TRAFFIC_KPI_UNITS: dict[str, str] = {  # also in fleet.metrics.KPI_UNITS
    "traffic_trips": "trips",
    "traffic_delayed_share": "share",
    "traffic_delay_mean_s": "s",
    "traffic_blocked_s": "s",
    "traffic_blocked_share": "share",
    "traffic_holds": "stops",
    "traffic_cycles": "trips",
    "traffic_forced": "trips",
}


def traffic_kpis(
    record: TrafficRecord,
    intervals: pd.DataFrame,
    agvs: Sequence[str],
    warmup_s: float,
    horizon_s: float,
) -> dict[str, float]:
    """The traffic KPIs (module docstring) of one run.

    Parameters
    ----------
    record : TrafficRecord
        The run's wait records.
    intervals : DataFrame
        The run's ``agv_intervals``.
    agvs : sequence of str
        Every AGV of the fleet (an AGV that never waited gets 0).
    warmup_s, horizon_s : float
        The measured window (s).
    """
    window = max(horizon_s - warmup_s, 0.0)
    trips = intervals[intervals["state"].isin(TRAVEL_STATES) & (intervals["start_s"] >= warmup_s)]
    if record.holding_points and "from_station" in trips.columns:
        # A leg that leaves a holding point goes on with the trip that reached it.
        trips = trips[~trips["from_station"].isin(record.holding_points)]
    waits = record.waits
    # A wait ends at its departure: count waits whose departure is in the window.
    late = waits[(waits["departure_s"] >= warmup_s) & (waits["delay_s"] > 0.0)]
    # Detours are one wait followed by two trips; the trip proper is counted once.
    delayed = late[late["resolution"] != "detour"]
    per_trip = late.groupby("trip")["delay_s"].sum() if len(late) else late["delay_s"]
    n_trips = len(trips)
    out: dict[str, float] = {
        "traffic_trips": float(n_trips),
        "traffic_delayed_share": delayed["trip"].nunique() / n_trips if n_trips else math.nan,
        "traffic_delay_mean_s": float(per_trip.mean()) if len(per_trip) else math.nan,
        "traffic_holds": float((late["place"] != late["from_station"]).sum()),
    }
    blocked = []
    for agv in agvs:
        mine = waits[waits["agv"] == agv]
        lo = np.maximum(mine["request_s"].to_numpy(), warmup_s)
        hi = np.minimum(mine["departure_s"].to_numpy(), horizon_s)
        total = float(np.clip(hi - lo, 0.0, None).sum())
        out[f"traffic_blocked_s.{agv}"] = total
        blocked.append(total)
    out["traffic_blocked_share"] = float(np.mean(blocked)) / window if window and agvs else math.nan
    out["traffic_cycles"] = float((waits["resolution"] == "cycle").sum())
    out["traffic_forced"] = float((waits["resolution"] == "forced").sum())
    return out


def traffic_factor_curve(
    runs: pd.DataFrame,
    fleet_key: str,
    traffic_key: str = "traffic.enabled",
    kpi: str = "throughput_per_h",
) -> pd.DataFrame:
    """The measured traffic factor against fleet size, from a study's runs table.

    The study sweeps ``fleet_key`` (a fleet-size key) and ``traffic_key`` (true/false) with
    common random numbers, so each replication with traffic has a twin without it on the same
    seed. The factor is the ratio of mean throughputs; its 95% interval comes from the paired
    per-seed ratios (Student t).

    Returns
    -------
    DataFrame
        One row per fleet size: ``fleet_key``, ``traffic_factor``, ``traffic_factor_low``,
        ``traffic_factor_high``, ``n`` (paired seeds), ``<kpi>_with``, ``<kpi>_without``.
    """
    import pandas as pd
    from scipy import stats

    for col in (fleet_key, traffic_key, kpi, "seed"):
        if col not in runs.columns:
            raise KeyError(f"{col!r} is not a column of the runs table")
    on = runs[traffic_key].map(_truthy)
    rows = []
    for size, group in runs.groupby(fleet_key, sort=True):
        with_t = group[on.loc[group.index]].set_index("seed")[kpi]
        without = group[~on.loc[group.index]].set_index("seed")[kpi]
        seeds = with_t.index.intersection(without.index)
        w, wo = with_t.loc[seeds].to_numpy(float), without.loc[seeds].to_numpy(float)
        ok = np.isfinite(w) & np.isfinite(wo) & (wo > 0)
        w, wo = w[ok], wo[ok]
        n = int(w.size)
        factor = float(w.mean() / wo.mean()) if n else math.nan
        low = high = math.nan
        if n >= 2:
            ratios = w / wo
            half = float(stats.t.ppf(0.975, n - 1) * ratios.std(ddof=1) / math.sqrt(n))
            low, high = factor - half, factor + half
        rows.append(
            {
                fleet_key: size,
                "traffic_factor": factor,
                "traffic_factor_low": low,
                "traffic_factor_high": high,
                "n": n,
                f"{kpi}_with": float(w.mean()) if n else math.nan,
                f"{kpi}_without": float(wo.mean()) if n else math.nan,
            }
        )
    return pd.DataFrame(rows)


def _truthy(value: object) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes", "on")
    return bool(value)
