"""The traffic factor of a study that sweeps traffic management on and off with the fleet size.

A study whose sweep holds ``traffic.enabled: [true, false]`` and a fleet-size key
(``fleet.agvs.<type>``) runs every fleet size with and without traffic management on the same
seeds (common random numbers). :func:`traffic_factor_table` turns its runs table into the traffic
factor (throughput with traffic over without) per fleet size with its paired-seed 95% interval
(:func:`fleet.traffic.traffic_factor_curve`), once per combination of the other swept keys
(layouts, rules), which are told apart by the ``others`` column.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

TRAFFIC_KEY = "traffic.enabled"
FLEET_KEY_PREFIX = "fleet.agvs."


def traffic_sweep_keys(sweep_keys: Sequence[str]) -> list[str]:
    """The fleet-size keys a traffic factor can be drawn against (none unless traffic is swept).

    Parameters
    ----------
    sweep_keys : sequence of str
        The study's swept dotted keys.

    Returns
    -------
    list of str
        The swept ``fleet.agvs.*`` keys when ``traffic.enabled`` is swept too, else ``[]``.
    """
    if TRAFFIC_KEY not in sweep_keys:
        return []
    return [k for k in sweep_keys if k.startswith(FLEET_KEY_PREFIX)]


def traffic_factor_table(
    runs: pd.DataFrame,
    sweep_keys: Sequence[str],
    fleet_key: str,
    kpi: str = "throughput_per_h",
) -> pd.DataFrame | None:
    """The traffic factor against ``fleet_key``, per combination of the other swept keys.

    Parameters
    ----------
    runs : DataFrame
        The study's runs table (:mod:`fleet.study.results`): ``seed``, the swept-key columns and
        the KPI columns, one row per (configuration, replication).
    sweep_keys : sequence of str
        The swept keys (must hold ``traffic.enabled`` and ``fleet_key``).
    fleet_key : str
        The fleet-size key the factor is drawn against.
    kpi : str
        The KPI whose ratio is the factor (throughput, parts/h).

    Returns
    -------
    DataFrame or None
        The columns of :func:`fleet.traffic.traffic_factor_curve` (``fleet_key``,
        ``traffic_factor``, ``traffic_factor_low``, ``traffic_factor_high``, ``n`` paired
        seeds, ``<kpi>_with``, ``<kpi>_without``) plus ``others`` (``key=value, ...`` of the
        other swept keys, ``""`` when there are none), one row per fleet size and group; None
        when no fleet size has a run with traffic and its twin without (traffic swept over one
        value only).

    Raises
    ------
    KeyError
        When ``sweep_keys`` lacks ``traffic.enabled`` or ``fleet_key``, or the runs table lacks
        one of the columns used.
    """
    from fleet.study.results import labelled_groups
    from fleet.traffic import traffic_factor_curve

    if TRAFFIC_KEY not in sweep_keys or fleet_key not in sweep_keys:
        raise KeyError(f"the sweep must hold {TRAFFIC_KEY!r} and {fleet_key!r}")
    others = [k for k in sweep_keys if k not in (TRAFFIC_KEY, fleet_key)]
    frames = []
    for label, part in labelled_groups(runs, others):
        curve = traffic_factor_curve(part, fleet_key, TRAFFIC_KEY, kpi)
        curve["others"] = label
        frames.append(curve)
    table = pd.concat(frames, ignore_index=True)
    if not (table["n"] > 0).any():
        return None
    return table
