"""The trajectory JSON of ARCHITECTURE.md (``agv-trajectory/1``): writing and reading it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from fleet.errors import InputFileError
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import Vehicle

FORMAT = "agv-trajectory/1"


def trajectory_document(
    trajectory: Trajectory,
    vehicle: Vehicle,
    *,
    start: tuple[float, float, float],
    goal: tuple[float, float, float | None],
    compute_time_s: float,
    status: str,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON document for one planned trajectory (every vehicle parameter, payload included)."""
    doc: dict[str, Any] = {
        "format": FORMAT,
        "vehicle": vehicle.to_dict(),
        "payload_kg": vehicle.payload_kg,
        "start": {"x": start[0], "y": start[1], "theta": start[2]},
        "goal": {"x": goal[0], "y": goal[1], "theta": goal[2]},
        "passing_points": np.asarray(trajectory.points, dtype=float).tolist(),
        "intervals": trajectory.to_json_intervals(),
        "total_time": float(trajectory.total_time),
        "compute_time": float(compute_time_s),
        "status": status,
    }
    if extra:
        doc.update(extra)
    return doc


def write_trajectory_json(path: Path, document: dict[str, Any]) -> None:
    """Write the document, creating parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1), encoding="utf-8")


def read_trajectory_json(path: Path) -> tuple[Trajectory, Vehicle, dict[str, Any]]:
    """Read a trajectory JSON back: the trajectory, the vehicle it was planned for, the document."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputFileError(path, "", f"not a readable trajectory JSON ({exc})") from None
    if doc.get("format") != FORMAT:
        raise InputFileError(path, "format", f"expected {FORMAT!r}, got {doc.get('format')!r}")
    trajectory = Trajectory.from_json_intervals(doc["passing_points"], doc["intervals"])
    vehicle = Vehicle.from_dict(doc["vehicle"])
    return trajectory, vehicle, doc
