"""Bounds on scenario and study values, chosen so that every run and study can finish.

Each bound is stated in the error a value beyond it raises (``docs/formats.md`` lists them). They
are generous for a manufacturing cell: a year of simulated time, a part per second, a million
parts per run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import Field

#: Simulated time of one run (s): a year.
MAX_HORIZON_S = 365 * 86400.0
#: Any other duration of the YAML (handling, processing, delays; s): the horizon bound.
MAX_DURATION_S = MAX_HORIZON_S
#: Releases of one part type (parts/h): one a second.
MAX_RATE_PER_H = 3600.0
#: Shortest release interval (s).
MIN_INTERVAL_S = 1.0
#: Mean time between a machine's failures (s).
MIN_MEAN_UPTIME_S = 1.0
#: Parts that the horizon and the release rates ask for in one run, over all part types.
MAX_RELEASES = 1_000_000
#: Replications of a study, and runs of a study (configurations times replications).
MAX_REPLICATIONS = 10_000
MAX_RUNS = 100_000
#: Seeds are non-negative and fit 63 bits (numpy's SeedSequence takes any such integer).
MAX_SEED = 2**63 - 1

#: A duration (s) in [0, MAX_DURATION_S].
Seconds = Annotated[float, Field(ge=0, le=MAX_DURATION_S)]
#: A seed in [0, MAX_SEED].
Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]


def check_seed(seed: int, what: str = "seed") -> int:
    """``seed`` if it is an integer in [0, MAX_SEED]; else a :class:`~fleet.errors.FleetError`."""
    from fleet.errors import FleetError

    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise FleetError(f"{what}: must be an integer from 0 to 2**63 - 1, got {seed!r}")
    return seed


#: Why a bound is where it is, by the key's last name (said in the message).
_WHY = {
    "horizon_s": "a year of simulated time",
    "warmup_s": "a year of simulated time",
    "rate_per_h": "a part a second",
    "interval_s": "a part a second",
    "replications": "runs must finish",
    "step_s": "the departure search tries lookahead_s / step_s departures",
    "retry_s": "a blocked AGV retries this often",
}
_SYMBOL = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def error_reason(err: Mapping[str, Any]) -> str:
    """The reason of one pydantic error: ``input should be greater than 0 (got -3)``.

    Range errors state the bound (and, for the bounds of this module, why it is there); type
    errors say what was given instead of a number.
    """
    kind = str(err["type"])
    value = err.get("input")
    shown = "" if isinstance(value, dict | list) or value is None else f" (got {value!r})"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key missing"
    msg = str(err["msg"]).removeprefix("Value error, ")
    if kind in _SYMBOL:  # pydantic's words name the bound; add why it is there
        name = next((str(p) for p in reversed(err["loc"]) if isinstance(p, str)), "")
        if name in _WHY and kind.startswith("less"):
            msg += f" ({_WHY[name]})"
    if isinstance(value, bool) and kind in ("float_type", "int_type"):
        msg = "must be a number, not true/false"
    if isinstance(value, str) and kind in ("float_type", "int_type"):
        msg = "must be a number, not a string (no quotes)"
    return f"{msg[:1].lower()}{msg[1:]}{shown}"
