"""The prefilter of committed motions by time window and swept box (fleet.traffic.prefilter).

References: the one-motion test :func:`may_meet` for the list version, and the exact test
(:func:`first_conflict`) at departures from ``now`` on for what the prefilter leaves out.
"""

from __future__ import annotations

import math

import numpy as np

from fleet.traffic.conflicts import first_conflict
from fleet.traffic.prefilter import SweptBoxes, may_meet, near_motions
from fleet.traffic.spacetime import Motion, Placed, grown_footprint
from planner.vehicle.parameters import rbk

VEH = rbk()


def straight(start: tuple[float, float], heading: float, speed: float, t_end: float) -> Motion:
    t = np.linspace(0.0, t_end, 401)
    x = start[0] + speed * math.cos(heading) * t
    y = start[1] + speed * math.sin(heading) * t
    return Motion(grown_footprint(VEH, 0.1), t, x, y, np.full_like(t, heading))


def test_near_motions_keeps_what_may_meet_keeps_and_leaves_out_only_free_ones() -> None:
    rng = np.random.default_rng(3)
    cand = straight((-10.0, 0.0), 0.0, 2.0, 10.0)
    others = [
        straight(
            (float(rng.uniform(-12, 12)), float(rng.uniform(-12, 12))),
            float(rng.uniform(-math.pi, math.pi)),
            float(rng.uniform(0.5, 2.0)),
            float(rng.uniform(4.0, 12.0)),
        )
        for _ in range(12)
    ]
    swept = {id(m): SweptBoxes.of(m) for m in (cand, *others)}
    mine = swept[id(cand)]
    kept_any = left_any = False
    for now in (0.0, 3.0, 7.5, 15.0):
        moving = [Placed(m, float(rng.uniform(-10.0, 10.0)), f"B{i}") for i, m in enumerate(others)]
        near = near_motions(mine, swept, moving, now)
        assert near == [p for p in moving if may_meet(mine, swept[id(p.motion)], p, now)]
        for p in moving:
            if p in near:
                kept_any = True
                continue
            left_any = True
            for dep in np.arange(now, now + 20.0, 0.5):
                assert first_conflict(Placed(cand, float(dep), "A"), [p]) is None
    assert kept_any and left_any
    # A motion without swept boxes is always kept.
    extra = Placed(straight((40.0, 40.0), 0.0, 1.0, 2.0), 0.0, "C")
    assert near_motions(mine, swept, [extra], 0.0) == [extra]
