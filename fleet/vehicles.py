"""Loading vehicle types from YAML: a ``vehicles:`` mapping of name -> docs/model.md parameters."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from fleet.errors import InputFileError
from planner.errors import VehicleError
from planner.vehicle.parameters import Vehicle

DEFAULT_VEHICLE_FILE = Path(__file__).resolve().parent.parent / "vehicles" / "default.yaml"


def read_yaml(path: Path) -> Any:
    """Parse a YAML file; a missing file or a syntax error is an :class:`InputFileError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputFileError(path, "", f"cannot read file ({exc.strerror})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputFileError(path, "", f"not valid YAML: {exc}") from None


def load_vehicles(path: Path) -> dict[str, Vehicle]:
    """All vehicle types of a file, by name."""
    data = read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("vehicles"), dict):
        raise InputFileError(path, "vehicles", "the file must hold a 'vehicles:' mapping")
    vehicles: dict[str, Vehicle] = {}
    for name, params in data["vehicles"].items():
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise InputFileError(path, f"vehicles.{name}", "must be a mapping of parameters")
        try:
            vehicles[str(name)] = Vehicle.from_dict(params, name=str(name))
        except VehicleError as exc:
            raise InputFileError(path, f"vehicles.{name}", str(exc)) from None
    return vehicles


def load_vehicle(spec: str | None) -> Vehicle:
    """A vehicle from ``FILE:NAME`` (or just ``NAME`` in the shipped file); None gives ``rbk``."""
    if spec is None:
        spec = "rbk"
    path_text, sep, name = spec.rpartition(":")
    path = Path(path_text) if sep else DEFAULT_VEHICLE_FILE
    vehicles = load_vehicles(path)
    if name not in vehicles:
        raise InputFileError(
            path, f"vehicles.{name}", f"unknown vehicle (known: {', '.join(sorted(vehicles))})"
        )
    return vehicles[name]
