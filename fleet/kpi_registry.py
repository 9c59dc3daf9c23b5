"""Every KPI's name, unit, label, kind and direction, and how its values are written for people.

One registry feeds ``kpis.csv`` (the ``unit`` and ``label`` columns), the tables the commands print,
``fleet compare`` and both dashboards, so a KPI reads the same everywhere. Stored values keep their
base units (seconds, shares 0..1, counts as floats); only their text changes:

- counts as integers (``4844``);
- shares as percent (``83.7 %``);
- durations in seconds below 2 min, in minutes below 2 h, else as ``h:mm:ss``;
- everything else with three significant digits, never in e-notation;
- an interval as ``mean ± half-width`` in one unit, the half-width to two significant digits (or
  to the unit, when larger) and the mean to the same decimal place (``17.2 ± 2.8 min``).

A name with a ``.SUFFIX`` (``machine_utilisation.M1``) is the registered KPI of its base name for
one machine, part type, AGV or state; its label names the suffix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Kind = Literal["count", "share", "duration", "rate", "mean", "power", "energy"]
Better = Literal["higher", "lower"] | None


@dataclass(frozen=True)
class KpiInfo:
    """One KPI of the registry.

    Attributes
    ----------
    name : str
        Base name (the part before a ``.`` suffix), as in ``kpis.csv``.
    unit : str
        Unit of the stored value (``kpis.csv``): ``s``, ``share`` (0..1), ``parts/h``, ...
    label : str
        A short label for people (``"mean wait for an AGV"``).
    kind : str
        How values are written: ``count``, ``share``, ``duration``, ``rate``, ``mean``,
        ``power`` or ``energy``.
    better : {"higher", "lower", None}
        Which direction is better (None: neither, e.g. utilisation).
    """

    name: str
    unit: str
    label: str
    kind: Kind
    better: Better = None


def _entries() -> tuple[KpiInfo, ...]:
    k = KpiInfo
    return (
        k("throughput_per_h", "parts/h", "throughput", "rate", "higher"),
        k("parts_exited", "parts", "parts that left the cell", "count", "higher"),
        k("parts_released", "parts", "parts released", "count"),
        k("lead_time_mean_s", "s", "mean lead time", "duration", "lower"),
        k("lead_time_p95_s", "s", "95th percentile lead time", "duration", "lower"),
        k("requests", "requests", "transport requests", "count"),
        k("requests_unserved", "requests", "requests not picked up", "count", "lower"),
        k("wait_mean_s", "s", "mean wait for an AGV", "duration", "lower"),
        k("wait_p95_s", "s", "95th percentile wait", "duration", "lower"),
        k("wait_max_s", "s", "longest wait", "duration", "lower"),
        k("requests_waiting_mean", "requests", "requests waiting (time mean)", "mean", "lower"),
        k(
            "requests_waiting_growth_per_h",
            "requests/h",
            "growth of the waiting requests",
            "rate",
            "lower",
        ),
        k("agv_utilisation", "share", "AGV utilisation", "share"),
        k("agv_state_share", "share", "AGV time", "share"),
        k("empty_travel_share", "share", "empty share of travel", "share", "lower"),
        k("machine_utilisation", "share", "processing", "share", "higher"),
        k("machine_blocked", "share", "blocked", "share", "lower"),
        k("machine_down", "share", "down", "share", "lower"),
        k("input_queue_mean", "parts", "input queue (time mean)", "mean", "lower"),
        k("output_queue_mean", "parts", "output queue (time mean)", "mean", "lower"),
        k("battery_soc_min", "share", "lowest state of charge", "share", "higher"),
        k("battery_charges", "charges", "charges begun", "count"),
        k("traction_power_mean_kw", "kW", "mean traction power (fleet)", "power", "lower"),
        k("traction_energy_per_part_kj", "kJ/part", "traction energy per part", "energy", "lower"),
        # traffic management (fleet.traffic.kpis; only when it is on)
        k("traffic_trips", "trips", "trips under traffic management", "count"),
        k("traffic_delayed_share", "share", "trips delayed by traffic", "share", "lower"),
        k("traffic_delay_mean_s", "s", "mean traffic delay", "duration", "lower"),
        k("traffic_blocked_s", "s", "time blocked by traffic", "duration", "lower"),
        k("traffic_blocked_share", "share", "time blocked by traffic", "share", "lower"),
        k("traffic_holds", "stops", "stops at holding points", "count", "lower"),
        k("traffic_cycles", "trips", "waits ended to break a cycle", "count", "lower"),
        k("traffic_forced", "trips", "departures without a free slot", "count", "lower"),
    )


REGISTRY: dict[str, KpiInfo] = {info.name: info for info in _entries()}
"""Base KPI name -> :class:`KpiInfo`."""


def kpi_info(name: str) -> KpiInfo:
    """The registry entry of a KPI name (``base`` or ``base.SUFFIX``); unknown names get a plain
    entry (no unit, the name as label, three significant digits)."""
    base = name.split(".", 1)[0]
    return REGISTRY.get(base, KpiInfo(base, "", base, "mean"))


def kpi_unit(name: str) -> str:
    """Unit of the stored value of a KPI (empty when unknown)."""
    return kpi_info(name).unit


def kpi_label(name: str) -> str:
    """The label of a KPI for people; a ``.SUFFIX`` is named after it (``processing, M1``)."""
    info = kpi_info(name)
    if "." in name:
        return f"{info.label}, {name.split('.', 1)[1]}"
    return info.label


def _decimals(value: float, significant: int) -> int:
    """Decimal places that show ``significant`` digits of ``value`` (0 to 6, never negative)."""
    if value == 0 or not math.isfinite(value):
        return 0
    return max(0, min(6, significant - 1 - math.floor(math.log10(abs(value)))))


def _fixed(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    return "0" if text.lstrip("-").strip("0.") == "" else text


def _clock(seconds: float) -> str:
    s = round(abs(seconds))
    sign = "-" if seconds < 0 and s else ""
    return f"{sign}{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _scale(info: KpiInfo, value: float) -> tuple[float, str]:
    """The factor from the stored value to the written one, and the written unit."""
    if info.kind == "share":
        return 100.0, "%"
    if info.kind == "duration":
        size = abs(value) if math.isfinite(value) else 0.0
        if size < 120.0:
            return 1.0, "s"
        if size < 7200.0:
            return 1.0 / 60.0, "min"
        return 1.0, "h:mm:ss"
    return 1.0, info.unit


def display_unit(name: str, value: float) -> str:
    """The unit a KPI's value is written in (``%`` for shares, ``min`` for a 17-minute wait)."""
    return _scale(kpi_info(name), value)[1]


def format_number(name: str, value: float) -> str:
    """A KPI value written without its unit (``4844``, ``83.7``, ``17.2``, ``2:03:10``)."""
    if value is None or not math.isfinite(float(value)):
        return "–"
    info = kpi_info(name)
    value = float(value)
    factor, unit = _scale(info, value)
    if unit == "h:mm:ss":
        return _clock(value)
    if info.kind == "count":
        return f"{round(value):d}"
    shown = value * factor
    return _fixed(shown, _decimals(shown, 3))


def format_kpi(name: str, value: float) -> str:
    """A KPI value with its unit (``83.7 %``, ``17.2 min``, ``201 parts/h``)."""
    text = format_number(name, value)
    unit = display_unit(name, float(value)) if text != "–" else ""
    if not unit:
        return text
    return f"{text} {unit}" if unit != "%" else f"{text} %"


_DURATION_FACTORS = {"s": 1.0, "min": 1.0 / 60.0, "h:mm:ss": 1.0}


def format_interval(
    name: str,
    mean: float,
    half_width: float,
    *,
    unit: bool = True,
    written_in: str | None = None,
) -> str:
    """``mean ± half-width`` in one written unit (``17.2 ± 2.8 min``); the mean alone when the
    half-width is not finite.

    Parameters
    ----------
    name : str
        The KPI.
    mean, half_width : float
        In the stored unit.
    unit : bool
        Append the written unit.
    written_in : str, optional
        The written unit to use (a table column shares one: ``s``, ``min`` or ``h:mm:ss`` for
        durations); by default :func:`display_unit` of the mean.
    """
    if mean is None or not math.isfinite(float(mean)):
        return "–"
    info = kpi_info(name)
    factor, shown_unit = _scale(info, float(mean))
    if written_in is not None and info.kind == "duration" and written_in in _DURATION_FACTORS:
        factor, shown_unit = _DURATION_FACTORS[written_in], written_in
    finite_half = half_width is not None and math.isfinite(float(half_width))
    if shown_unit == "h:mm:ss":
        text = _clock(mean) + (f" ± {_clock(half_width)}" if finite_half else "")
    else:
        m = float(mean) * factor
        h = float(half_width) * factor if finite_half else 0.0
        digits = _decimals(h, 2) if h > 0 else _decimals(m, 3)
        if info.kind == "count" and (h >= 1 or not finite_half):
            digits = 0
        text = _fixed(m, digits) + (f" ± {_fixed(h, digits)}" if finite_half else "")
    return f"{text} {shown_unit}" if unit and shown_unit else text
