"""Which configurations of a study have no steady state: their queues grow without bound.

An overloaded cell (too few AGVs for the work) never settles: the waiting requests pile up for as
long as it runs, and its waiting-time "interval" depends on the run's length, not on the cell.
The runs measure the trend of the waiting requests, ``requests_waiting_growth_per_h`` (the mean
over the second half of the KPI window minus the mean over the first half, over half the window,
:mod:`fleet.metrics`); near zero in steady state. A configuration is flagged when that growth
is at least ``min_growth_per_h`` and its 95% interval over the replications lies above zero (with
one replication, on the value alone).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

GROWTH_KPI = "requests_waiting_growth_per_h"
MIN_GROWTH_PER_H = 1.0
"""Smallest growth of the waiting requests (requests per hour) that is flagged."""


@dataclass(frozen=True)
class Unstable:
    """A configuration whose waiting requests grow: its label and the growth's interval."""

    configuration: int
    label: str
    growth_per_h: float
    low: float
    high: float
    n: int

    def message(self) -> str:
        """One line for the command output and the dashboard."""
        spread = (
            f"95% interval {self.low:.1f} to {self.high:.1f}" if self.n >= 2 else "one replication"
        )
        return (
            f"{self.label}: no steady state, the waiting requests grow by "
            f"{self.growth_per_h:.1f} per hour ({spread}); its waits and lead times grow with the "
            "run's length, so their intervals describe this horizon only"
        )


def unstable_configurations(
    summary: pd.DataFrame, *, min_growth_per_h: float = MIN_GROWTH_PER_H
) -> list[Unstable]:
    """The configurations of a summary table (:mod:`fleet.study.results`) whose waiting requests
    grow without bound (see the module docstring); empty when the summary lacks the growth KPI."""
    rows = summary[summary["kpi"] == GROWTH_KPI]
    out = []
    for _, row in rows.sort_values("configuration", kind="stable").iterrows():
        mean, low, high, n = (
            float(row["mean"]),
            float(row["ci_low"]),
            float(row["ci_high"]),
            int(row["n"]),
        )
        steady = mean < min_growth_per_h or (n >= 2 and not low > 0.0)
        if not steady:
            out.append(Unstable(int(row["configuration"]), str(row["label"]), mean, low, high, n))
    return out
