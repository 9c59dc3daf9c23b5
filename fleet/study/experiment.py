"""Study files: a base scenario, a grid of changes to it, replications with common random numbers.

A study is its own file kind: a YAML file (in ``experiments/``, beside the scenarios) whose only
top-level key is ``study:``::

    study:
      name: fleet-size              # results go to results/<name>/ (default: the file's stem)
      scenario: fmc-default.yaml    # a scenario file (relative to this file) or an inline mapping
      set:                          # fixed changes applied to every configuration (dotted keys)
        travel_model: dynamic
      sweep:                        # a grid: every combination of the listed values, in file order
        fleet.agvs.rbk: [2, 3, 4, 6]
        dispatching: [nearest_vehicle, assignment]
      replications: 5               # runs per configuration (>= 1)
      seed: 2026                    # study seed (default: the scenario's seed)
      warmup_s: 1800                # overrides the scenario's warm-up and horizon (optional)
      horizon_s: 14400

Keys of ``sweep`` and ``set`` are dotted paths into the scenario (``fleet.agvs.rbk``,
``dispatching``, ``layout``, ``part_types.housing.release.rate_per_h``,
``part_types.housing.routing[0].time.mode_s``). A path must exist in the validated base scenario
(defaults included): an unknown key is an :class:`InputFileError` naming ``sweep.<key>``. File
values (``layout``, ``fleet.vehicles_file``, ``part_types.*.release.file``) are relative to the base
scenario file (to the study file for an inline scenario).

Common random numbers: replication ``r`` runs with the same seed in every configuration, derived
with :class:`numpy.random.SeedSequence` from ``(study seed, r)`` only.

A study without ``sweep`` has one configuration (the base scenario); a swept key with an empty list
of values makes the grid empty, which is an error, as is ``replications < 1``.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from fleet.errors import InputFileError
from fleet.files import check_name
from fleet.limits import MAX_HORIZON_S, MAX_REPLICATIONS, MAX_RUNS, Seed, error_reason
from fleet.vehicles import read_yaml

_PATH_KEYS = (
    re.compile(r"^layout$"),
    re.compile(r"^fleet\.vehicles_file$"),
    re.compile(r"^part_types\.[^.]+\.release\.file$"),
)
_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


class StudySpec(BaseModel):
    """The validated ``study:`` mapping of a study file."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    name: str | None = Field(None, min_length=1)
    scenario: str | dict[str, Any]
    set: dict[str, Any] = Field(default_factory=dict)
    sweep: dict[str, list[Any]] = Field(default_factory=dict)
    replications: int = Field(ge=1, le=MAX_REPLICATIONS)
    seed: Seed | None = None
    warmup_s: float | None = Field(None, ge=0, le=MAX_HORIZON_S)
    horizon_s: float | None = Field(None, gt=0, le=MAX_HORIZON_S)

    @field_validator("name")
    @classmethod
    def _folder_name(cls, name: str | None) -> str | None:
        return None if name is None else check_name(name, "name")


@dataclass(frozen=True)
class Configuration:
    """One point of the grid.

    Attributes
    ----------
    index : int
        Position in the grid (0-based, file order of the sweep keys, last key fastest).
    values : tuple of (key, value)
        The swept keys and this configuration's values, in sweep order.
    data : dict
        The full scenario mapping of this configuration (file paths absolute).
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    data: dict[str, Any]

    @property
    def label(self) -> str:
        """``key=value, ...`` (``base`` when nothing is swept)."""
        return ", ".join(f"{k}={_short(v)}" for k, v in self.values) or "base"

    def digest(self) -> str:
        """A hash of the scenario content of this configuration (for resuming)."""
        text = json.dumps(self.data, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Experiment:
    """A loaded study file.

    Attributes
    ----------
    name : str
        Study name (the results folder is ``results/<name>/``).
    path : Path
        The study file.
    scenario_dir : Path
        Directory that relative paths of the base scenario are resolved against.
    configurations : tuple of Configuration
        The expanded grid (at least one).
    sweep_keys : tuple of str
        The swept dotted keys, in file order.
    replications : int
        Replications per configuration (>= 1).
    seed : int
        Study seed; replication seeds come from :func:`replication_seed`.
    """

    name: str
    path: Path
    scenario_dir: Path
    configurations: tuple[Configuration, ...]
    sweep_keys: tuple[str, ...]
    replications: int
    seed: int

    def seeds(self) -> list[int]:
        """The seed of each replication (shape (replications,)), shared by every configuration."""
        return [replication_seed(self.seed, r) for r in range(self.replications)]

    @property
    def n_runs(self) -> int:
        """Configurations times replications."""
        return len(self.configurations) * self.replications


def replication_seed(study_seed: int, replication: int) -> int:
    """The seed of replication ``replication``: from ``SeedSequence(study_seed).spawn`` child r.

    Depends on the study seed and the replication only, never on the configuration (common random
    numbers).
    """
    seq = np.random.SeedSequence(int(study_seed), spawn_key=(int(replication),))
    return int(seq.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def load_experiment(path: Path | str) -> Experiment:
    """Read a study file, check its sweep against the base scenario and expand the grid."""
    path = Path(path)
    return experiment_from_data(read_yaml(path), path)


def experiment_from_data(raw: Any, path: Path) -> Experiment:
    """Check a study mapping (``{"study": {...}}``) as if read from ``path`` (errors name it;
    relative files are found from its folder) and expand the grid."""
    from fleet.scenario import ScenarioSpec

    if not isinstance(raw, dict) or "study" not in raw:
        raise InputFileError(path, "study", "a study file must hold a 'study:' mapping")
    extra = sorted(set(raw) - {"study"})
    if extra:
        raise InputFileError(path, extra[0], "unknown key (a study file holds only 'study:')")
    if not isinstance(raw["study"], dict):
        raise InputFileError(path, "study", "must be a mapping")
    try:
        spec = StudySpec.model_validate(raw["study"])
    except ValidationError as exc:
        err = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")[0]
        key = ".".join(["study", *(str(p) for p in err["loc"])])
        raise InputFileError(path, key, error_reason(err)) from None
    try:
        check_name(spec.name or path.stem, "the study's name (the file's stem)")
    except ValueError as exc:
        raise InputFileError(path, "study.name", str(exc)) from None

    if isinstance(spec.scenario, str):
        scenario_path = (path.resolve().parent / spec.scenario).resolve()
        base = read_yaml(scenario_path)
        if not isinstance(base, dict):
            raise InputFileError(scenario_path, "", "the file must hold a mapping of scenario keys")
        scenario_dir = scenario_path.parent
    else:
        base = copy.deepcopy(spec.scenario)
        scenario_path, scenario_dir = path, path.resolve().parent
    try:
        full = ScenarioSpec.model_validate(base).model_dump()
    except ValidationError as exc:
        from fleet.scenario import _input_error

        raise _input_error(scenario_path, exc) from None

    for key in spec.set:
        if not _has_path(full, _split(path, f"set.{key}", key)):
            raise InputFileError(path, f"set.{key}", "no such key in the scenario")
    # A sweep may vary a key inside a section that `set` switches on (a machine's breakdowns).
    with_set = copy.deepcopy(base)
    for key, value in spec.set.items():
        _set_path(with_set, _split(path, f"set.{key}", key), copy.deepcopy(value))
    try:
        full_set = ScenarioSpec.model_validate(with_set).model_dump()
    except ValidationError as exc:
        from fleet.scenario import _input_error

        first = _input_error(path, exc)
        reason = f"makes the scenario invalid: {first.key}: {first.reason}"
        raise InputFileError(path, "set", reason) from None
    for key in spec.sweep:
        if not _has_path(full_set, _split(path, f"sweep.{key}", key)):
            raise InputFileError(path, f"sweep.{key}", "no such key in the scenario")
    for key, values in spec.sweep.items():
        if not values:
            raise InputFileError(path, f"sweep.{key}", "empty list of values: the grid is empty")

    fixed = dict(spec.set)
    if spec.warmup_s is not None:
        fixed["warmup_s"] = spec.warmup_s
    if spec.horizon_s is not None:
        fixed["horizon_s"] = spec.horizon_s
    base = _absolute_paths(base, scenario_dir)
    for key, value in fixed.items():
        _set_path(base, _split(path, key, key), _absolute(key, value, scenario_dir))

    keys = tuple(spec.sweep)
    n_configurations = math.prod(len(spec.sweep[k]) for k in keys)
    if n_configurations * spec.replications > MAX_RUNS:  # checked before the grid is built
        raise InputFileError(
            path,
            "study.replications",
            f"{n_configurations} configurations × {spec.replications} replications = "
            f"{n_configurations * spec.replications} runs; at most {MAX_RUNS:,} per study",
        )
    configurations = []
    for index, combo in enumerate(itertools.product(*(spec.sweep[k] for k in keys))):
        data = copy.deepcopy(base)
        for key, value in zip(keys, combo, strict=True):
            _set_path(data, _split(path, key, key), _absolute(key, value, scenario_dir))
        data["name"] = f"{spec.name or path.stem}-c{index:03d}"
        configurations.append(Configuration(index, tuple(zip(keys, combo, strict=True)), data))
    if not configurations:
        raise InputFileError(path, "sweep", "the grid is empty")
    seed = spec.seed if spec.seed is not None else int(full.get("seed", 0))
    return Experiment(
        name=spec.name or path.stem,
        path=path,
        scenario_dir=scenario_dir,
        configurations=tuple(configurations),
        sweep_keys=keys,
        replications=spec.replications,
        seed=seed,
    )


def portable_study(path: Path | str) -> dict[str, Any]:
    """A study file's raw mapping with its file references made absolute.

    The returned mapping, written anywhere, loads to the same configurations as ``path`` (used by
    ``fleet bench study`` to run a changed copy of a study file from a temporary folder). The name
    is made explicit (the file's stem by default), and only the references that are relative to
    the study file's folder change: the ``scenario`` file, or, for an inline scenario, its own file
    keys and file values under ``set`` and ``sweep``.
    """
    path = Path(path)
    raw = read_yaml(path)
    if not isinstance(raw, dict) or not isinstance(raw.get("study"), dict):
        raise InputFileError(path, "study", "a study file must hold a 'study:' mapping")
    study = copy.deepcopy(raw["study"])
    study.setdefault("name", path.stem)
    here = path.resolve().parent
    scenario = study.get("scenario")
    if isinstance(scenario, str):
        study["scenario"] = str((here / scenario).resolve())
    elif isinstance(scenario, dict):
        study["scenario"] = _absolute_paths(scenario, here)
        for key, value in (study.get("set") or {}).items():
            study["set"][key] = _absolute(key, value, here)
        for key, values in (study.get("sweep") or {}).items():
            if isinstance(values, list):
                study["sweep"][key] = [_absolute(key, v, here) for v in values]
    return {"study": study}


def _split(path: Path, where: str, key: str) -> list[str | int]:
    """``a.b[2].c`` -> ``["a", "b", 2, "c"]``."""
    parts: list[str | int] = []
    pos = 0
    for match in _PART.finditer(key):
        if match.start() != pos and key[pos : match.start()] != ".":
            break
        parts.append(match.group(1) if match.group(1) is not None else int(match.group(2)))
        pos = match.end()
    if not parts or pos != len(key):
        raise InputFileError(path, where, "not a dotted key path (like fleet.agvs.rbk)")
    return parts


def _has_path(data: Any, parts: list[str | int]) -> bool:
    node = data
    for part in parts:
        if isinstance(node, dict) and isinstance(part, str) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(node, list) and isinstance(part, str) and part.isdigit():
            if int(part) >= len(node):
                return False
            node = node[int(part)]
        else:
            return False
    return True


def _set_path(data: dict[str, Any], parts: list[str | int], value: Any) -> None:
    """Set a nested value, creating mappings that the raw file left to defaults."""
    node: Any = data
    for part in parts[:-1]:
        if isinstance(node, list):
            node = node[int(part)]
            continue
        child = node.get(part)
        if not isinstance(child, dict | list):
            child = {}  # a section the raw file left to its defaults
            node[part] = child
        node = child
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def _is_path_key(key: str) -> bool:
    return any(p.match(key) for p in _PATH_KEYS)


def _absolute(key: str, value: Any, base: Path) -> Any:
    if _is_path_key(key) and isinstance(value, str):
        return str((base / value).resolve())
    return value


def _absolute_paths(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """A copy of a raw scenario mapping with its file references made absolute."""
    out = copy.deepcopy(data)
    if isinstance(out.get("layout"), str):
        out["layout"] = _absolute("layout", out["layout"], base)
    fleet = out.get("fleet")
    if isinstance(fleet, dict) and isinstance(fleet.get("vehicles_file"), str):
        fleet["vehicles_file"] = _absolute("fleet.vehicles_file", fleet["vehicles_file"], base)
    for pt in (out.get("part_types") or {}).values():
        release = pt.get("release") if isinstance(pt, dict) else None
        if isinstance(release, dict) and isinstance(release.get("file"), str):
            release["file"] = _absolute("part_types.x.release.file", release["file"], base)
    return out


def _short(value: Any) -> str:
    if isinstance(value, str) and ("/" in value or "\\" in value):
        return Path(value).stem
    return str(value)
