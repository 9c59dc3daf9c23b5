"""Which configurations have no steady state (hand-made summaries and a hand-made event log)."""

from __future__ import annotations

import pandas as pd
import pytest

from fleet.study.stability import unstable_configurations


def _summary(rows: list[tuple[int, float, float, float, int]]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "configuration": c,
                "label": f"fleet.agvs.rbk={c + 2}",
                "kpi": "requests_waiting_growth_per_h",
                "n": n,
                "mean": mean,
                "ci_low": low,
                "ci_high": high,
            }
            for c, mean, low, high, n in rows
        ]
    )


def test_growing_queues_are_flagged_and_steady_ones_not() -> None:
    summary = _summary(
        [
            (0, 22.5, 19.8, 25.1, 5),  # grows, interval above zero
            (1, 0.8, 0.2, 1.4, 5),  # above zero but below 1 request/h
            (2, 3.0, -0.5, 6.5, 5),  # the interval reaches zero
            (3, 4.0, float("nan"), float("nan"), 1),  # one replication: the value alone
        ]
    )
    flagged = unstable_configurations(summary)
    assert [u.configuration for u in flagged] == [0, 3]
    assert "fleet.agvs.rbk=2: no steady state" in flagged[0].message()
    assert "22.5 per hour" in flagged[0].message()
    assert unstable_configurations(summary.assign(kpi="other")) == []


def test_the_growth_kpi_is_the_slope_of_a_linear_backlog() -> None:
    """Requests raised at 0, 100, 200, ... never picked up: the waiting count rises by one every
    100 s, a slope of 36 per hour; the KPI (second half's mean minus the first's over half the
    window) gives exactly that for a linear trend (here over [0, 3600), up to the step)."""
    from types import SimpleNamespace

    from fleet.metrics import compute_kpis
    from fleet.sim.records import EVENT_COLUMNS

    times = [100.0 * k for k in range(36)]
    events = pd.DataFrame(
        [
            {c: None for c in EVENT_COLUMNS}
            | {"time_s": t, "kind": "part", "event": "request", "request_id": f"R{k}"}
            for k, t in enumerate(times)
        ],
        columns=list(EVENT_COLUMNS),
    )
    intervals = pd.DataFrame(columns=["agv", "state", "start_s", "end_s"])
    spec = SimpleNamespace(warmup_s=0.0, horizon_s=3600.0, part_types={}, machines={})
    scenario = SimpleNamespace(spec=spec, agvs=lambda: [None])
    kpis = compute_kpis(scenario, events, intervals)  # type: ignore[arg-type]
    # step function n(t) = floor(t / 100) + 1: halves' means 9.5 and 27.5, over 0.5 h -> 36
    assert kpis["requests_waiting_growth_per_h"] == pytest.approx(36.0)
