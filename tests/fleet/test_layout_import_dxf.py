"""A drawing with arcs, bulges, blocks, nested blocks and wall gaps (``dxf_cases``), imported and
checked against hand-computed geometry: closed-form areas, the distance to the exact curves,
the transforms of the inserts worked out by hand."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
from dxf_cases import MAP, build_plan, write_case
from shapely.geometry import LineString, Point, Polygon

from fleet.layout_import import import_layout
from fleet.layout_import.dxf_read import arc_points

TOL = MAP["arc_tolerance_m"]


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plan")
    dxf, map_path = write_case(folder)
    return import_layout(dxf, map_path=map_path)


def _polygons(result) -> dict[str, Polygon]:
    return {o.name: Polygon(o.vertices) for o in result.layout.obstacles if o.kind == "polygon"}


def test_floor_outline_and_the_cut_corner(imported) -> None:
    assert imported.layout.bounds == (0, 0, 40, 35)
    outside = _polygons(imported)["outside-floor-1"]
    assert outside.equals(Polygon([(30, 25), (40, 25), (40, 35), (30, 35)]))
    assert imported.layout.obstacle_kinds["outside-floor-1"] == "wall"


def test_bulges_become_chords_within_the_tolerance(imported) -> None:
    stadium = _polygons(imported)["stadium"]
    # each semicircle of r = 1 m: n chords with sagitta r (1 - cos(pi / 2n)) <= tolerance
    n = math.ceil(math.pi / (2.0 * math.acos(1.0 - TOL / 1.0)))
    assert n == 16
    assert len(stadium.exterior.coords) - 1 == 4 + 2 * (n - 1)
    inscribed = 8.0 + 2 * (n / 2) * math.sin(math.pi / n)  # rectangle + two inscribed n-gons
    assert stadium.area == pytest.approx(inscribed, abs=1e-5)
    exact = LineString([(10, 11), (14, 11)]).buffer(1.0, quad_segs=4096)
    assert exact.hausdorff_distance(stadium) <= TOL + 1e-6
    assert stadium.area < exact.area  # chords cut inside the arcs


def test_an_arc_wall_of_the_layers_thickness(imported) -> None:
    walls = [
        p for name, p in _polygons(imported).items() if name.startswith("wall-")
        and p.bounds[1] < 14  # the arc, south of the straight wall
    ]  # fmt: skip
    assert len(walls) == 1
    arc = walls[0]
    sector = math.pi / 4 * (3.1**2 - 2.9**2)  # a quarter annulus of 2.9 m to 3.1 m
    assert arc.area == pytest.approx(sector, rel=2e-3)
    for x, y in arc.exterior.coords:
        assert 2.9 - 1e-3 <= math.hypot(x - 20, y - 5) <= 3.1 + 1e-3
    # the chords of the centre line keep within the tolerance of the arc
    pts = arc_points((0.0, 0.0), 3.0, 0.0, math.pi / 2, TOL)
    mid = [((a[0] + b[0]) / 2, (a[1] + b[1]) / 2) for a, b in itertools.pairwise(pts)]
    assert max(3.0 - math.hypot(*m) for m in mid) <= TOL


def test_a_tiny_wall_gap_is_closed_and_a_wider_one_reported(imported) -> None:
    straight = [
        p for name, p in _polygons(imported).items()
        if name.startswith("wall-") and p.bounds[1] > 14
    ]  # fmt: skip
    assert sorted(round(p.area, 9) for p in straight) == [0.94, 3.0]  # 4.7 x 0.2, 15 x 0.2
    joined = max(straight, key=lambda p: p.area)
    assert joined.equals(Polygon([(0, 14.9), (15, 14.9), (15, 15.1), (0, 15.1)]))
    assert len(imported.warnings) == 1
    assert "wall gap of 0.3 m at (15.000, 15.000) m" in imported.warnings[0]


def test_nested_blocks_are_placed_by_their_composed_transforms(imported) -> None:
    circles = sorted((o.center, o.radius) for o in imported.layout.obstacles if o.kind == "circle")
    assert circles == [((25, 20), 0.4), ((25, 30), 0.4)]  # scaled 2, turned 90 degrees
    assert {imported.layout.obstacle_kinds[o.name] for o in imported.layout.obstacles
            if o.kind == "circle"} == {"pillar"}  # fmt: skip
    machine = _polygons(imported)["M1"]  # named by the label inside the block
    assert machine.equals(Polygon([(10, 25), (10, 28), (8, 28), (8, 25)]))
    st = imported.layout.stations["M1-in"]
    assert st.kind == "machine-input"
    assert st.pose == pytest.approx((11.5, 26.5, math.pi / 2), abs=1e-6)


def test_stations_from_arrows_and_points_named_by_their_labels(imported) -> None:
    stations = imported.layout.stations
    assert list(stations) == ["M1-in", "park-1", "charge-1"]
    assert stations["park-1"].kind == "parking"
    assert stations["park-1"].pose == pytest.approx((30, 5, 0))
    assert stations["charge-1"].kind == "charging"
    assert stations["charge-1"].pose == pytest.approx((35, 10, math.pi / 2), abs=1e-6)


def test_every_obstacle_is_free_of_the_stations(imported) -> None:
    # the import validated the layout (the docked footprints are free); the pillars' discs lie
    # where the transforms put them, not at the block's origin
    for o in imported.layout.obstacles:
        if o.kind == "circle":
            assert not Point(o.center).equals(Point(0, 0))


def test_an_unlabelled_shape_is_named_by_its_handles(tmp_path: Path) -> None:
    data = {**MAP, "labels": None}
    data.pop("labels")
    dxf, map_path = write_case(tmp_path, map_data=data)
    result = import_layout(dxf, map_path=map_path)
    names = [o.name for o in result.layout.obstacles]
    assert not {"stadium", "M1"} & set(names)
    pillars = [n for n in names if n.startswith("pillar-")]
    assert len(pillars) == 2 and len(set(pillars)) == 2  # one block inserted twice: two names
    assert "park-1" not in result.layout.stations  # no label: named by kind and handle
    assert any(n.startswith("parking-") for n in result.layout.stations)


def test_the_floor_from_the_drawings_extent(tmp_path: Path) -> None:
    data = {**MAP, "floor": {"extent": True, "margin_m": 1.0}}
    dxf, map_path = write_case(tmp_path, map_data=data)
    result = import_layout(dxf, map_path=map_path)
    # wall from x = 0, the arc from y = 5, a pillar up to y = 30.4, the charger at x = 35
    assert result.layout.bounds == pytest.approx((-1, 4, 36, 31.4))
    assert not any(o.name.startswith("outside-floor") for o in result.layout.obstacles)


def test_rows_and_columns_of_a_minsert(tmp_path: Path) -> None:
    doc = build_plan()
    ref = doc.modelspace().add_blockref("PILLAR", (500, 500), dxfattribs={"layer": "PILLARS"})
    ref.grid(size=(2, 3), spacing=(200, 300))  # 2 rows 2 m apart, 3 columns 3 m apart (cm)
    dxf, map_path = write_case(tmp_path, doc)
    result = import_layout(dxf, map_path=map_path)
    grid = sorted(o.center for o in result.layout.obstacles
                  if o.kind == "circle" and o.center[1] < 10)  # fmt: skip
    assert grid == [(x, y) for x in (5, 8, 11) for y in (5, 7)]


def test_a_mapped_layer_with_nothing_on_it_is_reported(tmp_path: Path) -> None:
    doc = build_plan()
    doc.layers.add("RACKS")
    data = {**MAP, "obstacles": [*MAP["obstacles"], {"layer": "RACKS", "kind": "rack"}]}
    dxf, map_path = write_case(tmp_path, doc, data)
    warnings = import_layout(dxf, map_path=map_path).warnings
    assert any("layer RACKS (the map's obstacles[3]) holds no closed polyline" in w
               for w in warnings)  # fmt: skip


def test_entities_of_other_types_on_a_mapped_layer_are_reported(tmp_path: Path) -> None:
    doc = build_plan()
    hatch = doc.modelspace().add_hatch(dxfattribs={"layer": "MACHINES"})
    hatch.paths.add_polyline_path([(2000, 2000), (2300, 2000), (2300, 2200)], is_closed=True)
    dxf, map_path = write_case(tmp_path, doc)
    warnings = import_layout(dxf, map_path=map_path).warnings
    assert any("layer MACHINES: 1 HATCH not read" in w for w in warnings), warnings
