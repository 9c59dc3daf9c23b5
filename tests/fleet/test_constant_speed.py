"""The constant-speed model with speed zones, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from fleet.constant_speed import zone_stretches, zoned_time_s
from fleet.routes import trapezoid_time_s
from planner.geometry.collision import Footprint
from planner.geometry.zones import SpeedZone, ZoneMap
from planner.vehicle.parameters import rbk


def test_without_stretches_it_is_the_trapezoid() -> None:
    for distance in (0.5, 4.0, 30.0):
        assert zoned_time_s(distance, [], 1.5, 0.5) == pytest.approx(
            trapezoid_time_s(distance, 1.5, 0.5), rel=1e-3
        )


def test_a_zone_in_the_middle_of_a_straight() -> None:
    # 0 → 1.5 m/s in 3 s (2.25 m); 1.5 → 1.0 before the zone (1 s, 1.25 m); 10 m at 1.0;
    # 1.0 → 1.5 (1 s, 1.25 m); 1.5 → 0 (3 s, 2.25 m); 2 × 6.5 m at 1.5 between
    expected = 3 + 1 + 10 + 1 + 3 + 2 * 6.5 / 1.5
    assert zoned_time_s(30.0, [(10.0, 20.0, 1.0)], 1.5, 0.5) == pytest.approx(expected, rel=2e-3)
    # a zone above the set speed changes nothing
    assert zoned_time_s(30.0, [(10.0, 20.0, 2.0)], 1.5, 0.5) == pytest.approx(
        trapezoid_time_s(30.0, 1.5, 0.5), rel=1e-3
    )


def test_stretches_follow_the_footprint_on_each_segment() -> None:
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    zone = ZoneMap((SpeedZone("dock", 1.0, vertices=((10, -3), (12, -3), (12, 3), (10, 3))),))
    ((lo, hi, limit),) = zone_stretches(np.array([[0.0, 0.0], [30.0, 0.0]]), vehicle, zone)
    assert limit == 1.0
    assert lo == pytest.approx(10 - fp.front_m, abs=0.02)
    assert hi == pytest.approx(12 + fp.rear_m, abs=0.02)
    # driven the other way, the front and rear swap
    ((lo, hi, _),) = zone_stretches(np.array([[30.0, 0.0], [0.0, 0.0]]), vehicle, zone)
    assert lo == pytest.approx(30 - 12 - fp.front_m, abs=0.02)
    assert hi == pytest.approx(30 - 10 + fp.rear_m, abs=0.02)
    # an L: the zone lies beside the first leg (0.7 m off: free) and across the second
    beside = ZoneMap((SpeedZone("b", 1.0, vertices=((5, 0.7), (9, 0.7), (9, 3), (5, 3))),))
    assert zone_stretches(np.array([[0.0, 0.0], [10.0, 0.0]]), vehicle, beside) == []
    corner = np.array([[0.0, 0.0], [7.0, 0.0], [7.0, 10.0]])
    ((lo, hi, _),) = zone_stretches(corner, vehicle, beside)
    # heading north from the bend on, the front (1.6 m ahead) is in the zone at once
    assert lo == pytest.approx(7.0, abs=0.03)
    assert hi == pytest.approx(7.0 + 3.0 + fp.rear_m, abs=0.03)
