"""The AGV timeline's data: state shares per time bucket (the whole run) and the exact intervals.

Zoomed out, a bar per interval misleads: bars narrower than a pixel are drawn a pixel wide, and the
state drawn last covers the others. So the timeline draws, per AGV and time bucket, the share of
the bucket spent in each state (stacked within the AGV's row, so every state keeps its true share
at any zoom), and switches to the exact intervals once the view is short enough for them to be
wider than a pixel (the page's script, :mod:`fleet.figures.timeline`). The bucket edges include
the end of the warm-up and the horizon, so the buckets inside the KPI window add up to the
``agv_state_share`` KPIs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

NICE_BUCKETS_S = (60, 120, 300, 600, 900, 1200, 1800, 3600, 7200, 10800, 21600, 43200, 86400)
"""Bucket widths (s) the timeline chooses from: the smallest giving at most ``max_buckets``."""


def bucket_edges(
    run_end_s: float, *, max_buckets: int = 100, cuts: tuple[float, ...] = ()
) -> NDArray[np.float64]:
    """Bucket edges (s) from 0 to ``run_end_s``: a nice width, plus the ``cuts`` (warm-up end,
    horizon) inside the run as extra edges.

    Parameters
    ----------
    run_end_s : float
        End of the last interval (s).
    max_buckets : int
        At most this many buckets of the regular width (before the cuts are added).
    cuts : tuple of float
        Times (s) that must be edges.
    """
    width = next((w for w in NICE_BUCKETS_S if run_end_s / w <= max_buckets), None)
    if width is None:
        width = math.ceil(run_end_s / max_buckets)
    regular = np.arange(0.0, run_end_s, float(width))
    extra = [c for c in cuts if 0.0 < c < run_end_s]
    return np.unique(np.concatenate([regular, extra, [run_end_s]]))


def state_buckets(intervals: pd.DataFrame, edges: NDArray[np.float64]) -> pd.DataFrame:
    """Seconds each AGV spent in each state within each bucket.

    Parameters
    ----------
    intervals : DataFrame
        ``agv_intervals`` (``agv, state, start_s, end_s``).
    edges : ndarray, shape (b + 1,)
        Bucket edges (s), increasing.

    Returns
    -------
    DataFrame
        ``agv, state, bucket, start_s, end_s, seconds`` (rows with seconds > 0 only), sorted by
        AGV, bucket and state.
    """
    lo, hi = edges[:-1], edges[1:]
    rows = []
    for (agv, state), group in intervals.groupby(["agv", "state"], sort=True):
        start = group["start_s"].to_numpy(float)
        end = group["end_s"].to_numpy(float)
        # time in the state up to t, at every edge: sum of clip(t - start, 0, end - start)
        order = np.argsort(start, kind="stable")
        start, end = start[order], end[order]
        up_to = np.array([np.clip(t - start, 0.0, end - start).sum() for t in edges])
        seconds = np.diff(up_to)
        keep = seconds > 0
        rows.append(
            pd.DataFrame(
                {
                    "agv": agv,
                    "state": state,
                    "bucket": np.flatnonzero(keep),
                    "start_s": lo[keep],
                    "end_s": hi[keep],
                    "seconds": seconds[keep],
                }
            )
        )
    columns = ["agv", "state", "bucket", "start_s", "end_s", "seconds"]
    if not rows:
        return pd.DataFrame(columns=columns)
    out = pd.concat(rows, ignore_index=True)
    return out.sort_values(["agv", "bucket", "state"], kind="stable").reset_index(drop=True)


@dataclass(frozen=True)
class TimelineData:
    """What the timeline draws.

    Attributes
    ----------
    agvs : tuple of str
        AGV names, top row first.
    states : tuple of str
        The states present, in drawing order.
    buckets : DataFrame
        :func:`state_buckets` over :attr:`edges`.
    edges : ndarray
        Bucket edges (s).
    exact : dict
        The intervals in compact columns for the page's script: ``agv`` and ``state`` (indices
        into :attr:`agvs`, :attr:`states`), ``start``, ``end`` (s, 0.1 s), ``request``, ``part``,
        ``from``, ``to`` (indices into ``names``), ``payload`` (kg), ``names``.
    """

    agvs: tuple[str, ...]
    states: tuple[str, ...]
    buckets: pd.DataFrame
    edges: NDArray[np.float64]
    exact: dict[str, Any]


def timeline_data(
    intervals: pd.DataFrame, states: tuple[str, ...], *, cuts: tuple[float, ...] = ()
) -> TimelineData:
    """The buckets and the compact exact intervals of a run (``cuts``: warm-up end, horizon)."""
    agvs = tuple(sorted(str(a) for a in intervals["agv"].unique()))
    run_end = float(intervals["end_s"].max()) if len(intervals) else 0.0
    edges = bucket_edges(run_end, cuts=cuts)
    names: dict[str, int] = {}

    def codes(column: str) -> list[int]:
        return [names.setdefault(str(v), len(names)) for v in intervals[column].astype(str)]

    agv_index = {a: i for i, a in enumerate(agvs)}
    state_index = {s: i for i, s in enumerate(states)}
    exact = {
        "agv": [agv_index[str(a)] for a in intervals["agv"]],
        "state": [state_index.get(str(s), -1) for s in intervals["state"]],
        "start": np.round(intervals["start_s"].to_numpy(float), 1).tolist(),
        "end": np.round(intervals["end_s"].to_numpy(float), 1).tolist(),
        "request": codes("request_id"),
        "part": codes("part_id"),
        "from": codes("from_station"),
        "to": codes("to_station"),
        "payload": np.round(intervals["payload_kg"].to_numpy(float), 1).tolist(),
    }
    # the AGVs a traffic wait yields to (blocked intervals; empty elsewhere or without traffic)
    if "waits_on" in intervals:
        exact["waits"] = [
            names.setdefault(str(v), len(names)) for v in intervals["waits_on"].fillna("")
        ]
    exact["names"] = list(names)
    return TimelineData(agvs, states, state_buckets(intervals, edges), edges, exact)
