"""The compiled footprint-zone test against shapely's intersects predicate."""

import numpy as np
import shapely

from planner.geometry.collision import Footprint
from planner.geometry.zones import SpeedZone, ZoneMap
from planner.vehicle.parameters import rbk

# a rectangle, a non-convex L with a notch, a thin sliver and a triangle
ZONES = (
    SpeedZone("box", 1.0, ((2.0, 2.0), (5.0, 2.0), (5.0, 4.0), (2.0, 4.0))),
    SpeedZone(
        "ell", 1.5, ((8.0, 1.0), (12.0, 1.0), (12.0, 2.0), (9.0, 2.0), (9.0, 6.0), (8.0, 6.0))
    ),
    SpeedZone("sliver", 0.8, ((1.0, 7.0), (9.0, 7.0), (9.0, 7.05), (1.0, 7.05))),
    SpeedZone("tri", 1.2, ((11.0, 5.0), (14.0, 8.0), (10.0, 9.0))),
)


def _shapely_pairs(fp: Footprint, poses: np.ndarray) -> set[tuple[int, int]]:
    rects = shapely.polygons(fp.corners(poses[:, 0], poses[:, 1], poses[:, 2]))
    out = set()
    for j, z in enumerate(ZONES):
        hit = shapely.intersects(rects, z.geometry())
        out |= {(int(i), j) for i in np.flatnonzero(hit)}
    return out


def test_contacts_are_shapely_intersects_on_random_poses() -> None:
    rng = np.random.default_rng(7)
    n = 20000
    poses = np.column_stack(
        [rng.uniform(-1.0, 16.0, n), rng.uniform(-1.0, 11.0, n), rng.uniform(-np.pi, np.pi, n)]
    )
    fp = Footprint.of(rbk())
    i, j = ZoneMap(ZONES).contacts(fp, poses)
    got = set(zip(i.tolist(), j.tolist(), strict=True))
    want = _shapely_pairs(fp, poses)
    assert got == want
    assert 2000 < len(want) < n  # both verdicts are common


def test_touching_edges_and_containment_count_as_contact() -> None:
    fp = Footprint.of(rbk())
    zones = ZoneMap(ZONES[:1])
    half = fp.half_width_m
    # body heading east, its left side exactly on the box's bottom edge y = 2: touching
    edge = np.array([[3.5, 2.0 - half, 0.0]])
    # a tiny box zone wholly inside the body, no edges meeting
    inner = ZoneMap((SpeedZone("in", 1.0, ((0.0, -0.05), (0.1, -0.05), (0.1, 0.05), (0.0, 0.05))),))
    # the body wholly inside a big zone
    outer = ZoneMap(
        (SpeedZone("out", 1.0, ((-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0))),)
    )
    centre = np.array([[0.0, 0.0, 0.3]])
    assert zones.contacts(fp, edge)[0].tolist() == [0]
    assert zones.contacts(fp, edge - np.array([0.0, 1e-6, 0.0]))[0].size == 0
    assert inner.contacts(fp, centre)[0].tolist() == [0]
    assert outer.contacts(fp, centre)[0].tolist() == [0]
    for zmap, pose in ((zones, edge), (inner, centre), (outer, centre)):
        rect = shapely.polygons(fp.corners(pose[:, 0], pose[:, 1], pose[:, 2]))
        assert bool(shapely.intersects(rect, zmap.zones[0].geometry())[0])
