"""Stations in and out of the VDMA Layout Interchange Format (LIF 1.0, JSON).

Read: the stations of one layout of a LIF file (``stationId``, ``stationPosition`` x, y, theta;
where a station has no position or no theta, its first interaction node's position and the
node's ``theta`` for the vehicle type). LIF has no station kinds: a station's kind comes from the
map's ``lif.kinds`` (glob patterns of station ids), else from its ``stationDescription`` when
that names a kind (as :func:`lif_document` writes it), else from ``lif.default_kind``.

Written: every station of a layout as a LIF station with one interaction node at its docked pose
(``theta`` in [-pi, pi]), no edges (routes here are free-ranging, not a guide-path network).
Only ``exportTimestamp`` differs between two exports of the same layout.

The ``vdma-lif`` package was not used: it validates with ``assert`` (gone under ``python -O``,
and its errors name no key) and checks no version; the part of the schema read here is modelled
with pydantic, as the layout files are.
"""

from __future__ import annotations

import fnmatch
import json
import math
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from fleet.errors import InputFileError
from fleet.layout import Layout
from fleet.layout_import.geometry import rounded
from fleet.layout_import.mapping import LifMap, known_kind
from fleet.limits import error_reason

#: The LIF versions this reads (the 1.0 schema; patch releases change no field).
LIF_VERSION = re.compile(r"^1\.0\.\d+$")
WRITTEN_VERSION = "1.0.0"


class _Lif(BaseModel):
    # LIF files carry many keys this does not read (edges' trajectories, actions): allowed.
    model_config = ConfigDict(extra="allow", frozen=True, strict=True, allow_inf_nan=False)


class _Meta(_Lif):
    lifVersion: str
    projectIdentification: str
    creator: str
    exportTimestamp: str


class _Position(_Lif):
    x: float
    y: float
    theta: float | None = None


class _NodeProperty(_Lif):
    vehicleTypeId: str
    theta: float | None = None


class _Node(_Lif):
    nodeId: str = Field(min_length=1)
    nodePosition: _Position
    vehicleTypeNodeProperties: list[_NodeProperty]


class _Station(_Lif):
    stationId: str = Field(min_length=1)
    interactionNodeIds: list[str] = Field(min_length=1)
    stationName: str | None = None
    stationDescription: str | None = None
    stationPosition: _Position | None = None


class _Layout(_Lif):
    layoutId: str
    layoutVersion: str
    nodes: list[_Node]
    edges: list[dict[str, Any]]
    stations: list[_Station]


class _Collection(_Lif):
    metaInformation: _Meta
    layouts: list[_Layout] = Field(min_length=1)


def read_lif_stations(path: Path, spec: LifMap, map_path: str = "") -> list[dict[str, Any]]:
    """The stations of a LIF file as layout YAML items (``name``, ``kind``, ``pose``).

    Raises
    ------
    InputFileError
        Naming the file and the key: not JSON, another LIF version, a missing field, a station
        without position, orientation or kind, an unknown interaction node.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputFileError(path, "", f"cannot read file ({exc.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputFileError(path, "", f"not a JSON file ({exc})") from None
    version = data.get("metaInformation", {}).get("lifVersion") if isinstance(data, dict) else None
    if not isinstance(version, str) or not LIF_VERSION.match(version):
        raise InputFileError(
            path,
            "metaInformation.lifVersion",
            f"LIF version {version!r}: this reads LIF 1.0 files (lifVersion 1.0.x) only",
        )
    try:
        collection = _Collection.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) if isinstance(p, str) else f"[{p}]" for p in err["loc"])
        raise InputFileError(path, key.replace(".[", "["), error_reason(err)) from None
    layout = _choose_layout(collection, spec, path)
    nodes = {n.nodeId: n for n in layout.nodes}
    items: list[dict[str, Any]] = []
    seen: set[str] = set()
    for i, st in enumerate(layout.stations):
        key = f"layouts[{layout.layoutId}].stations[{i}] ({st.stationId})"
        if st.stationId in seen:
            raise InputFileError(path, key, f"duplicate stationId '{st.stationId}'")
        seen.add(st.stationId)
        node = nodes.get(st.interactionNodeIds[0])
        if node is None:
            raise InputFileError(
                path,
                key + ".interactionNodeIds[0]",
                f"no node with nodeId '{st.interactionNodeIds[0]}' in the layout",
            )
        x, y, theta = _pose(st, node, spec)
        if theta is None:
            raise InputFileError(
                path,
                key,
                "no orientation: neither stationPosition.theta nor a theta of its "
                "interaction node" + _for_type(spec),
            )
        kind = _kind(st, spec)
        if kind is None:
            raise InputFileError(
                path,
                key,
                "no kind: LIF has none; give lif.kinds or lif.default_kind in the "
                "map" + (f" {map_path}" if map_path else "") + " (or a stationDescription that "
                "names a kind)",
            )
        items.append(
            {"name": st.stationId, "kind": kind, "pose": [rounded(x), rounded(y), rounded(theta)]}
        )
    return items


def _for_type(spec: LifMap) -> str:
    return f" for vehicle type '{spec.vehicle_type_id}'" if spec.vehicle_type_id else ""


def _choose_layout(collection: _Collection, spec: LifMap, path: Path) -> _Layout:
    ids = [lay.layoutId for lay in collection.layouts]
    if spec.layout_id is not None:
        for lay in collection.layouts:
            if lay.layoutId == spec.layout_id:
                return lay
        raise InputFileError(
            path, "layouts", f"no layout '{spec.layout_id}' (layouts: {', '.join(ids)})"
        )
    if len(ids) > 1:
        raise InputFileError(
            path,
            "layouts",
            f"holds {len(ids)} layouts ({', '.join(ids)}): choose one with "
            "lif.layout_id in the map",
        )
    return collection.layouts[0]


def _pose(st: _Station, node: _Node, spec: LifMap) -> tuple[float, float, float | None]:
    pos = st.stationPosition
    x, y = (pos.x, pos.y) if pos is not None else (node.nodePosition.x, node.nodePosition.y)
    theta = pos.theta if pos is not None else None
    if theta is None:
        for prop in node.vehicleTypeNodeProperties:
            if spec.vehicle_type_id in (None, prop.vehicleTypeId) and prop.theta is not None:
                theta = prop.theta
                break
    return x, y, theta


def _kind(st: _Station, spec: LifMap) -> str | None:
    for pattern, kind in spec.kinds.items():
        if fnmatch.fnmatchcase(st.stationId, pattern):
            return kind
    return known_kind(st.stationDescription) or spec.default_kind


def lif_document(
    layout: Layout, *, vehicle_type_id: str = "rbk", timestamp: datetime | None = None
) -> dict[str, Any]:
    """A LIF 1.0 collection of one layout holding the stations of ``layout``."""
    when = (timestamp or datetime.now(UTC)).astimezone(UTC)
    nodes, stations = [], []
    for st in layout.stations.values():
        x, y, heading = (float(v) for v in st.pose)
        theta = math.atan2(math.sin(heading), math.cos(heading))  # LIF's range [-pi, pi]
        theta = heading if abs(heading) <= math.pi else theta  # keep the file's value if it fits
        nodes.append(
            {
                "nodeId": st.name,
                "nodeName": st.name,
                "nodePosition": {"x": x, "y": y},
                "vehicleTypeNodeProperties": [{"vehicleTypeId": vehicle_type_id, "theta": theta}],
            }
        )
        stations.append(
            {
                "stationId": st.name,
                "stationName": st.name,
                "stationDescription": st.kind,
                "interactionNodeIds": [st.name],
                "stationPosition": {"x": x, "y": y, "theta": theta},
            }
        )
    return {
        "metaInformation": {
            "projectIdentification": layout.name,
            "creator": "agv-fleet-sim",
            "exportTimestamp": when.strftime("%Y-%m-%dT%H:%M:%SZ"),
            "lifVersion": WRITTEN_VERSION,
        },
        "layouts": [
            {
                "layoutId": layout.name,
                "layoutName": layout.name,
                "layoutVersion": "1",
                "nodes": nodes,
                "edges": [],
                "stations": stations,
            }
        ],
    }
