"""The KPI registry writes every KPI the same way everywhere (hand-written expected texts)."""

from __future__ import annotations

import math

import pytest

from fleet.kpi_registry import (
    REGISTRY,
    display_unit,
    format_interval,
    format_kpi,
    format_number,
    kpi_info,
    kpi_label,
    kpi_unit,
)
from fleet.metrics import KPI_UNITS


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("requests", 4844.0, "4844 requests"),
        ("parts_exited", 1410.0, "1410 parts"),
        ("agv_utilisation", 0.837, "83.7 %"),
        ("agv_state_share.blocked", 0.16512, "16.5 %"),
        ("empty_travel_share", 0.0012345, "0.123 %"),
        ("wait_mean_s", 23.018, "23.0 s"),
        ("wait_mean_s", 1030.0, "17.2 min"),
        ("lead_time_mean_s", 7390.0, "2:03:10 h:mm:ss"),
        ("throughput_per_h", 58.773, "58.8 parts/h"),
        ("traction_power_mean_kw", 2.2101, "2.21 kW"),
        ("traction_energy_per_part_kj", 135.367, "135 kJ/part"),
        ("requests_waiting_mean", 0.0, "0 requests"),
        ("wait_mean_s", math.nan, "–"),
    ],
)
def test_values_are_written_for_people(name: str, value: float, text: str) -> None:
    assert format_kpi(name, value) == text


@pytest.mark.parametrize(
    ("name", "mean", "half", "text"),
    [
        ("wait_mean_s", 1030.0, 170.0, "17.2 ± 2.8 min"),
        ("wait_mean_s", 59.09, 17.4, "59 ± 17 s"),
        ("throughput_per_h", 36.69, 0.59, "36.69 ± 0.59 parts/h"),
        ("agv_utilisation", 0.99998, 0.000042, "99.9980 ± 0.0042 %"),
        ("requests", 559.2, 12.0, "559 ± 12 requests"),
        ("throughput_per_h", 12345.6, 789.0, "12346 ± 789 parts/h"),  # whole numbers at least
        ("wait_mean_s", 30.0, math.nan, "30.0 s"),
    ],
)
def test_intervals_share_one_unit_and_no_e_notation(
    name: str, mean: float, half: float, text: str
) -> None:
    assert format_interval(name, mean, half) == text
    assert "e+" not in text and "e-" not in text


def test_a_column_can_fix_the_duration_unit() -> None:
    assert (
        format_interval("wait_mean_s", 59.09, 17.4, unit=False, written_in="min") == "0.98 ± 0.29"
    )
    assert display_unit("wait_mean_s", 59.0) == "s"
    assert format_number("wait_mean_s", 59.09) == "59.1"


def test_every_stored_unit_comes_from_the_registry() -> None:
    assert KPI_UNITS == {name: info.unit for name, info in REGISTRY.items()}
    assert kpi_unit("traction_power_mean_kw") == "kW"
    assert kpi_unit("traction_energy_per_part_kj") == "kJ/part"
    assert kpi_unit("machine_utilisation.M1") == "share"
    assert kpi_label("machine_utilisation.M1") == "processing, M1"
    assert kpi_info("wait_mean_s").better == "lower"
    assert kpi_info("throughput_per_h").better == "higher"
    assert kpi_info("no_such_kpi").label == "no_such_kpi"
