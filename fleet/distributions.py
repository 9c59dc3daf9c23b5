"""Processing-time distributions of the scenario YAML, and samplers over a numpy Generator.

A distribution is written as ``{dist: NAME, ...parameters in seconds}`` or as a bare number (a
constant). Every sampler takes the run's :class:`numpy.random.Generator` and returns one time in
seconds, never negative.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from statistics import NormalDist
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from fleet.limits import MAX_DURATION_S

Sampler = Callable[[np.random.Generator], float]

_PARAMETERS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # name: (required parameters, optional parameters)
    "constant": (("value_s",), ()),
    "exponential": (("mean_s",), ()),
    "uniform": (("low_s", "high_s"), ()),
    "triangular": (("low_s", "mode_s", "high_s"), ()),
    "normal": (("mean_s", "std_s"), ("low_s", "high_s")),
    "lognormal": (("mean_s", "std_s"), ()),
}
_ALL = ("value_s", "mean_s", "std_s", "low_s", "mode_s", "high_s")


class Distribution(BaseModel):
    """A processing-time distribution (seconds).

    ``constant`` (value_s); ``exponential`` (mean_s); ``uniform`` (low_s, high_s); ``triangular``
    (low_s, mode_s, high_s); ``normal`` (mean_s, std_s, truncated to [low_s, high_s], low_s
    defaulting to 0); ``lognormal`` (mean_s and std_s of the time itself, not of its logarithm).
    """

    # strict: no bool or string taken for a number; every parameter finite and at most a year
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    dist: Literal["constant", "exponential", "uniform", "triangular", "normal", "lognormal"]
    value_s: float | None = Field(None, ge=0, le=MAX_DURATION_S)
    mean_s: float | None = Field(None, gt=0, le=MAX_DURATION_S)
    std_s: float | None = Field(None, ge=0, le=MAX_DURATION_S)
    low_s: float | None = Field(None, ge=0, le=MAX_DURATION_S)
    mode_s: float | None = Field(None, ge=0, le=MAX_DURATION_S)
    high_s: float | None = Field(None, gt=0, le=MAX_DURATION_S)

    @model_validator(mode="before")
    @classmethod
    def _number_is_constant(cls, data: Any) -> Any:
        if isinstance(data, int | float) and not isinstance(data, bool):
            return {"dist": "constant", "value_s": data}
        return data

    @model_validator(mode="after")
    def _check_parameters(self) -> Distribution:
        required, optional = _PARAMETERS[self.dist]
        missing = [p for p in required if getattr(self, p) is None]
        if missing:
            raise ValueError(f"{self.dist} distribution needs {', '.join(missing)}")
        extra = [p for p in _ALL if getattr(self, p) is not None and p not in required + optional]
        if extra:
            raise ValueError(f"{self.dist} distribution takes no {', '.join(extra)}")
        low = self.low_s if self.low_s is not None else 0.0
        high = self.high_s if self.high_s is not None else math.inf
        if low > high:
            raise ValueError("low_s must not exceed high_s")
        if self.dist == "uniform" and low == high:
            raise ValueError("uniform distribution needs low_s < high_s")
        if self.dist == "triangular":
            assert self.mode_s is not None
            if not low <= self.mode_s <= high or low == high:
                raise ValueError(
                    "triangular distribution needs low_s <= mode_s <= high_s, low < high"
                )
        if self.dist == "normal" and self.mean_s is not None and self.std_s == 0:
            if not low <= self.mean_s <= high:
                raise ValueError("normal distribution with std_s 0 needs mean_s inside [low, high]")
        return self

    def mean(self) -> float:
        """The mean (s); for the truncated normal, computed with the truncation."""
        if self.dist == "constant":
            return float(self.value_s)  # type: ignore[arg-type]
        if self.dist in ("exponential", "lognormal"):
            return float(self.mean_s)  # type: ignore[arg-type]
        if self.dist == "uniform":
            return 0.5 * (float(self.low_s) + float(self.high_s))  # type: ignore[arg-type]
        if self.dist == "triangular":
            return (float(self.low_s) + float(self.mode_s) + float(self.high_s)) / 3.0  # type: ignore[arg-type]
        return _truncated_normal_mean(
            float(self.mean_s),  # type: ignore[arg-type]
            float(self.std_s),  # type: ignore[arg-type]
            self.low_s if self.low_s is not None else 0.0,
            self.high_s if self.high_s is not None else math.inf,
        )

    def sampler(self) -> Sampler:
        """A function drawing one time (s) from a Generator."""
        if self.dist == "constant":
            value = float(self.value_s)  # type: ignore[arg-type]
            return lambda rng: value
        if self.dist == "exponential":
            mean = float(self.mean_s)  # type: ignore[arg-type]
            return lambda rng: float(rng.exponential(mean))
        if self.dist == "uniform":
            lo, hi = float(self.low_s), float(self.high_s)  # type: ignore[arg-type]
            return lambda rng: float(rng.uniform(lo, hi))
        if self.dist == "triangular":
            lo, mo, hi = float(self.low_s), float(self.mode_s), float(self.high_s)  # type: ignore[arg-type]
            return lambda rng: float(rng.triangular(lo, mo, hi))
        if self.dist == "lognormal":
            mean, std = float(self.mean_s), float(self.std_s)  # type: ignore[arg-type]
            sigma2 = math.log1p((std / mean) ** 2)
            mu, sigma = math.log(mean) - 0.5 * sigma2, math.sqrt(sigma2)
            return lambda rng: float(rng.lognormal(mu, sigma))
        mean, std = float(self.mean_s), float(self.std_s)  # type: ignore[arg-type]
        low = self.low_s if self.low_s is not None else 0.0
        high = self.high_s if self.high_s is not None else math.inf
        return _truncated_normal_sampler(mean, std, low, high)


def _truncated_normal_sampler(mean: float, std: float, low: float, high: float) -> Sampler:
    if std == 0.0:
        return lambda rng: mean
    unit = NormalDist()
    a, b = unit.cdf((low - mean) / std), unit.cdf((high - mean) / std)
    if b - a > 0.2:
        # Rejection: on average fewer than 5 draws.
        def draw(rng: np.random.Generator) -> float:
            while True:
                x = float(rng.normal(mean, std))
                if low <= x <= high:
                    return x

        return draw

    # Inverse transform on the truncated range (rare: most of the mass cut away).
    def invert(rng: np.random.Generator) -> float:
        u = min(max(float(rng.uniform(a, b)), 1e-300), 1.0 - 1e-16)
        return min(max(mean + std * unit.inv_cdf(u), low), high)

    return invert


def _truncated_normal_mean(mean: float, std: float, low: float, high: float) -> float:
    """Mean of N(mean, std²) truncated to [low, high]: mean + std (φ(α) − φ(β)) / (Φ(β) − Φ(α))."""
    if std == 0.0:
        return mean
    unit = NormalDist()
    alpha, beta = (low - mean) / std, (high - mean) / std
    pdf_b = 0.0 if math.isinf(beta) else unit.pdf(beta)
    mass = unit.cdf(beta) - unit.cdf(alpha)
    return mean + std * (unit.pdf(alpha) - pdf_b) / mass
