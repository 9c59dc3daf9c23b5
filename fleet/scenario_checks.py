"""The checks of a scenario that go beyond its schema: the files it refers to and the settings
it passes on (route settings, the dispatching rule), each an :class:`InputFileError` naming the
scenario file and the key."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import numpy.typing as npt

from fleet.errors import InputFileError
from fleet.limits import MAX_HORIZON_S, MAX_RELEASES


def file_digest(yaml_path: Path, path: Path) -> str:
    """SHA-256 of a file the scenario ``yaml_path`` refers to (its contents, not its name)."""
    import hashlib

    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise InputFileError(yaml_path, "", f"cannot read {path} ({exc.strerror})") from None


def warmup_problem(
    warmup_s: float, horizon_s: float, horizon_from: str = "horizon_s"
) -> str | None:
    """Why ``warmup_s`` does not fit the horizon (None when it does): the KPIs are rates over the
    time from the end of the warm-up to the horizon, which must not be empty."""
    if warmup_s < horizon_s:
        return None
    return (
        f"must be shorter than the horizon ({horizon_from}: {horizon_s:g} s): the KPIs are "
        "measured between the two"
    )


def check_warmup(path: Path, warmup_s: float, horizon_s: float, horizon_from: str) -> None:
    """The scenario ``path``'s ``warmup_s`` must end before a horizon set elsewhere
    (``horizon_from`` names where, e.g. a command's option)."""
    problem = warmup_problem(warmup_s, horizon_s, horizon_from)
    if problem is not None:
        raise InputFileError(path, "warmup_s", f"{problem} (got {warmup_s:g})")


def check_route_settings(path: Path, overrides: dict[str, float | int | bool]) -> None:
    """The ``route_settings`` keys must be scalar fields of planner.search.route.RouteSettings,
    of its field's type and within :data:`_ROUTE_SETTING_RANGES`."""
    import dataclasses

    from planner.search.route import RouteSettings

    known = {f.name for f in dataclasses.fields(RouteSettings) if f.name != "planner"}
    for name, value in overrides.items():
        if name not in known:
            raise InputFileError(
                path, f"route_settings.{name}", f"unknown key (known: {', '.join(sorted(known))})"
            )
        default = getattr(RouteSettings(), name)
        key = f"route_settings.{name}"
        if isinstance(value, bool) != isinstance(default, bool):
            raise InputFileError(path, key, f"wrong type ({value!r})")
        if isinstance(default, int) and not isinstance(value, int):
            raise InputFileError(path, key, f"must be a whole number, got {value!r}")
        if isinstance(value, bool):
            continue
        low, high = _ROUTE_SETTING_RANGES.get(name, (0.0, 1e6))
        if not low <= value <= high:
            raise InputFileError(path, key, f"must lie in [{low:g}, {high:g}], got {value!r}")


#: route_settings ranges: budgets and lengths that let a search end (the rest: [0, 1e6]).
_ROUTE_SETTING_RANGES: dict[str, tuple[float, float]] = {
    "time_limit_s": (0.001, 3600.0),  # per route; an hour is far beyond any route found
    "max_expansions": (1, 1_000_000),
    "lattice_expansions": (1, 10_000_000),
    "spacing_m": (0.001, 0.5),  # the dense check's sample spacing
    "step_m": (0.01, 100.0),
    "max_leg_m": (0.1, 1000.0),
    "min_spacing_m": (0.0, 100.0),
    "split_length_m": (0.1, 1000.0),
    "move_above_profile": (0.0, 10.0),  # a share of the path's profile time; 0 moves every route
}


def check_dispatching(path: Path, rule: str) -> None:
    """The dispatching rule must be a rule name or alias of :mod:`scheduler`."""
    from scheduler import DISPATCH_RULES, UnknownRuleError, canonical_rule_name

    try:
        canonical_rule_name(rule)
    except UnknownRuleError:
        raise InputFileError(
            path, "dispatching", f"unknown rule {rule!r} (known: {', '.join(DISPATCH_RULES)})"
        ) from None


def read_release_csv(yaml_path: Path, key: str, csv_path: Path) -> npt.NDArray[np.float64]:
    """Release times (s) from a CSV with a ``time_s`` column (or a single unnamed column)."""
    try:
        with csv_path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputFileError(yaml_path, key, f"cannot read {csv_path} ({exc.strerror})") from None
    if rows and rows[0] and rows[0][0].strip() == "time_s":
        rows = rows[1:]
    times: list[float] = []
    for i, row in enumerate(rows):
        if not row or not row[0].strip():
            continue
        try:
            t = float(row[0])
        except ValueError:
            raise InputFileError(
                yaml_path, key, f"{csv_path} row {i + 1}: {row[0]!r} is not a time in seconds"
            ) from None
        if t < 0:
            raise InputFileError(yaml_path, key, f"{csv_path} row {i + 1}: negative time {t}")
        if not t <= MAX_HORIZON_S:  # also nan and inf
            raise InputFileError(
                yaml_path,
                key,
                f"{csv_path} row {i + 1}: time {t} is not a finite time of at most "
                f"{MAX_HORIZON_S:g} s (a year)",
            )
        times.append(t)
    if not times:
        raise InputFileError(yaml_path, key, f"{csv_path} holds no release times")
    if len(times) > MAX_RELEASES:
        raise InputFileError(
            yaml_path, key, f"{csv_path} holds {len(times)} releases; at most {MAX_RELEASES:,}"
        )
    return np.sort(np.asarray(times, dtype=float))
