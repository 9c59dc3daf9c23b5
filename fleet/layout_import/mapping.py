"""The map file of a DXF import: which layers and blocks of a drawing are what (``docs/import.md``).

A drawing knows lines, circles and blocks on layers; a layout knows a floor, named obstacles of a
kind and named stations with a docked pose. The map says how one becomes the other::

    unit: mm                       # m, cm, mm, in or ft; absent: the drawing's $INSUNITS
    arc_tolerance_m: 0.005         # arcs and bulges become chords at most this far from the arc
    layout: {name: fmc-cell, clearance_m: 0.1}    # keys copied into the layout YAML
    floor: {layer: FLOOR}          # a closed outline; or {extent: true, margin_m: 1}
    labels: {layer: NAMES}         # a TEXT inside a shape (or near a station arrow) names it
    obstacles:
      - {layer: MACHINES, kind: machine}
      - {layer: WALLS, kind: wall, thickness_m: 0.2}   # open lines of a wall layer are walls
    wall_gaps: {join_m: 0.05, report_m: 1.0}
    stations:
      - {block: STATION}                       # attributes NAME, KIND, MACHINE; rotation: heading
      - {layer: PARKING, kind: parking}        # short lines from the docked CG along the heading
    lif: {default_kind: waypoint}              # for stations read from a LIF file

Every mistake is an :class:`~fleet.errors.InputFileError` naming the map file and the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from fleet.errors import InputFileError
from fleet.layout import STATION_KINDS, ObstacleKind, StationKind
from fleet.limits import error_reason
from fleet.vehicles import read_yaml

#: Metres per drawing unit, by the names the map accepts and by the DXF header's $INSUNITS code.
UNIT_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
INSUNITS = {1: "in", 2: "ft", 4: "mm", 5: "cm", 6: "m"}
Unit = Literal["m", "cm", "mm", "in", "ft"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class FloorMap(_Strict):
    """The floor: the bounding box of one closed outline on ``layer``, or the drawing's extent."""

    layer: str | None = Field(default=None, min_length=1)
    extent: bool = False
    margin_m: float = Field(default=0.0, ge=0, le=100.0)

    @model_validator(mode="after")
    def _one_source(self) -> FloorMap:
        if (self.layer is None) == (not self.extent):
            raise ValueError("give either 'layer' (a closed outline) or 'extent: true'")
        return self


class ObstacleLayer(_Strict):
    """Closed shapes (and, for walls, open lines of ``thickness_m``) on ``layer`` are ``kind``."""

    layer: str = Field(min_length=1)
    kind: ObstacleKind = "obstacle"
    thickness_m: float | None = Field(default=None, gt=0, le=10.0)


class WallGaps(_Strict):
    """Wall ends closer than ``join_m`` are joined; gaps up to ``report_m`` are reported."""

    join_m: float = Field(default=0.05, ge=0, le=1.0)
    report_m: float = Field(default=1.0, ge=0, le=10.0)


class StationSource(_Strict):
    """Stations from the inserts of ``block``, or from the arrows and points on ``layer``."""

    block: str | None = Field(default=None, min_length=1)
    layer: str | None = Field(default=None, min_length=1)
    kind: StationKind | None = None
    name_tag: str = "NAME"
    kind_tag: str = "KIND"
    machine_tag: str = "MACHINE"
    label_radius_m: float = Field(default=1.0, gt=0, le=100.0)

    @model_validator(mode="after")
    def _one_source(self) -> StationSource:
        if (self.block is None) == (self.layer is None):
            raise ValueError("give either 'block' (inserts) or 'layer' (arrows or points)")
        if self.layer is not None and self.kind is None:
            raise ValueError("stations drawn as arrows or points need a 'kind'")
        return self


class LabelLayer(_Strict):
    layer: str = Field(min_length=1)


class LifMap(_Strict):
    """How stations read from a LIF file get their kind (LIF has no kinds)."""

    layout_id: str | None = None
    vehicle_type_id: str | None = None
    kinds: dict[str, StationKind] = {}
    default_kind: StationKind | None = None


class ImportMap(_Strict):
    """A validated map file (see the module docstring)."""

    unit: Unit | None = None
    arc_tolerance_m: float = Field(default=0.005, ge=1e-5, le=1.0)
    layout: dict[str, Any] = {}
    floor: FloorMap | None = None
    labels: LabelLayer | None = None
    obstacles: list[ObstacleLayer] = []
    wall_gaps: WallGaps = WallGaps()
    stations: list[StationSource] = []
    lif: LifMap = LifMap()

    @model_validator(mode="after")
    def _layout_keys(self) -> ImportMap:
        for key in ("bounds", "obstacles", "stations"):
            if key in self.layout:
                raise ValueError(f"layout.{key} comes from the drawing; remove it from the map")
        return self


def parse_map(data: Any, path: str | Path = "<map>") -> ImportMap:
    """Validate a parsed map file; errors name the file and the key."""
    from fleet.layout import _loc

    path = str(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputFileError(path, "", "a map file must hold a mapping (unit, floor, ...)")
    try:
        spec = ImportMap.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise InputFileError(path, _loc(tuple(err["loc"]), data), error_reason(err)) from None
    return spec


def load_map(path: str | Path) -> ImportMap:
    """Load and validate a map file."""
    return parse_map(read_yaml(Path(path)), path)


def known_kind(text: str | None) -> str | None:
    """``text`` if it names a station kind, else None."""
    return text if text in STATION_KINDS else None
