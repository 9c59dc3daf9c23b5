"""Loading vehicle types from YAML: a ``vehicles:`` mapping of name -> docs/model.md parameters."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from fleet.errors import InputFileError
from planner.errors import VehicleError
from planner.vehicle.parameters import Vehicle

DEFAULT_VEHICLE_FILE = Path(__file__).resolve().parent.parent / "vehicles" / "default.yaml"


class _DuplicateKey(Exception):
    def __init__(self, key: str, at: tuple[int, int], first: tuple[int, int]) -> None:
        super().__init__(key)
        self.key, self.at, self.first = key, at, first

    def reason(self) -> str:
        def place(line: int, column: int) -> str:
            return (
                f"line {line}, column {column}" if self.at[0] == self.first[0] else f"line {line}"
            )

        return (
            f"duplicate key on {place(*self.at)} (first on {place(*self.first)}); "
            "YAML would keep only the last value"
        )


class _UniqueKeyLoader(yaml.SafeLoader):
    """The safe loader, refusing a mapping that repeats a key (YAML keeps the last silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, tuple[int, int]] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            mark = key_node.start_mark
            where = (mark.line + 1, mark.column + 1)
            try:
                if key in seen:
                    raise _DuplicateKey(str(key), where, seen[key])
            except TypeError:  # an unhashable key: the base loader reports it
                break
            seen[key] = where
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 reads 1e12 (no dot) as a string; 1.2 and every user mean a float. Quoted scalars
# stay strings, so rate_per_h: "22" is still refused.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def read_yaml(path: Path) -> Any:
    """Parse a YAML file; a missing file, a syntax error or a repeated key is an
    :class:`InputFileError` (a repeated key names its line)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputFileError(path, "", f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputFileError(path, "", "not a text file (UTF-8)") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except _DuplicateKey as dup:
        raise InputFileError(path, dup.key, dup.reason()) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" on line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise InputFileError(path, "", f"not valid YAML: {exc.problem}{where}") from None
    except yaml.YAMLError as exc:
        reason = " ".join(str(exc).split())
        raise InputFileError(path, "", f"not valid YAML: {reason}") from None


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
