"""Records of a run: plain tuples appended during the simulation, DataFrames built once at the end.

The per-event path only appends tuples to lists (no pandas in the loop). Column names and meanings
are the "Simulation results" contract of ``contracts.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

AGV_STATES = (
    "idle",
    "travel_empty",
    "loading",
    "travel_loaded",
    "unloading",
    "parking",
    "blocked",
    "charging",
)
"""Every state an AGV can be in (the ``state`` column of both frames)."""

PART_EVENTS = (
    "release",  # the part enters the cell at its source station
    "request",  # a transport request is raised at the pickup station
    "pickup",  # an AGV starts loading the part (the request's waiting ends)
    "deliver",  # the AGV has unloaded the part at the drop-off station
    "start",  # a machine starts processing the part
    "finish",  # the machine has finished the operation
    "output",  # the part is in the machine's output buffer (later than finish when blocked)
    "exit",  # the part has reached its sink and leaves the cell
)
"""The ``event`` values of part rows (``kind == "part"``); AGV rows have ``event == "state"``;
machine rows (``kind == "machine"``) have ``event`` ``down`` or ``up``."""

EVENT_COLUMNS = (
    "time_s",
    "kind",
    "agv",
    "state",
    "part_id",
    "part_type",
    "station",
    "request_id",
    "from_station",
    "to_station",
    "payload_kg",
    "event",
)
BATTERY_COLUMNS = ("time_s", "agv", "soc")
"""Columns of ``battery.parquet`` (runs with batteries)."""

INTERVAL_COLUMNS = (
    "agv",
    "state",
    "start_s",
    "end_s",
    "request_id",
    "part_id",
    "from_station",
    "to_station",
    "payload_kg",
    "waits_on",
)
"""Columns of ``agv_intervals``; ``waits_on`` (``blocked`` intervals of traffic waits only) joins
with commas the AGVs the waiting one yielded to, as in ``traffic_waits.csv``."""

EventRow = tuple[float, str, str, str, str, str, str, str, str, str, float, str]
IntervalRow = tuple[str, str, float, float, str, str, str, str, float, str]


class Recorder:
    """Collects event rows and AGV state intervals as tuples (cheap to append)."""

    __slots__ = ("_open", "battery", "events", "intervals")

    def __init__(self) -> None:
        self.events: list[EventRow] = []
        self.intervals: list[IntervalRow] = []
        # agv -> (state, start_s, request_id, part_id, from, to, payload_kg, waits_on)
        self._open: dict[str, tuple[str, float, str, str, str, str, float, str]] = {}
        self.battery: list[tuple[float, str, float]] = []  # (time_s, agv, soc)

    def agv_state(
        self,
        time_s: float,
        agv: str,
        state: str,
        station: str,
        *,
        request_id: str = "",
        part_id: str = "",
        part_type: str = "",
        from_station: str = "",
        to_station: str = "",
        payload_kg: float = 0.0,
    ) -> None:
        """An AGV enters ``state`` at ``time_s`` (s); closes its previous interval."""
        prev = self._open.get(agv)
        if prev is not None:
            self.intervals.append((agv, prev[0], prev[1], time_s, *prev[2:]))
        self._open[agv] = (
            state,
            time_s,
            request_id,
            part_id,
            from_station,
            to_station,
            payload_kg,
            "",
        )
        self.events.append(
            (
                time_s,
                "agv",
                agv,
                state,
                part_id,
                part_type,
                station,
                request_id,
                from_station,
                to_station,
                payload_kg,
                "state",
            )
        )

    def note_waits(self, agv: str, waits_on: str) -> None:
        """The open ``blocked`` interval of ``agv`` waits on the AGVs ``waits_on`` (names joined
        with commas); other states are left as they are."""
        prev = self._open.get(agv)
        if prev is not None and prev[0] == "blocked":
            self._open[agv] = (*prev[:7], waits_on)

    def part_event(
        self,
        time_s: float,
        event: str,
        part_id: str,
        part_type: str,
        station: str,
        *,
        request_id: str = "",
        agv: str = "",
        from_station: str = "",
        to_station: str = "",
        payload_kg: float = 0.0,
    ) -> None:
        """A part event (one of :data:`PART_EVENTS`) at ``time_s`` (s)."""
        self.events.append(
            (
                time_s,
                "part",
                agv,
                "",
                part_id,
                part_type,
                station,
                request_id,
                from_station,
                to_station,
                payload_kg,
                event,
            )
        )

    def machine_event(self, time_s: float, event: str, machine: str, station: str) -> None:
        """A machine goes ``down`` or comes back ``up`` (kind ``machine``; ``state`` holds the
        machine's name, ``station`` its input station)."""
        self.events.append(
            (time_s, "machine", "", machine, "", "", station, "", "", "", 0.0, event)
        )

    def battery_soc(self, time_s: float, agv: str, soc: float) -> None:
        """A state of charge (share of the capacity); linear in time between two samples."""
        self.battery.append((time_s, agv, soc))

    def battery_frame(self) -> pd.DataFrame:
        """``time_s, agv, soc`` in the order recorded (a step down is two rows at one time)."""
        import pandas as pd

        return pd.DataFrame(self.battery, columns=list(BATTERY_COLUMNS))

    def close(self, time_s: float) -> None:
        """Close every open AGV interval at the end of the run (s)."""
        for agv, prev in self._open.items():
            self.intervals.append((agv, prev[0], prev[1], time_s, *prev[2:]))
        self._open.clear()

    def frames(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        """The ``events`` and ``agv_intervals`` DataFrames (contract columns, stable order)."""

        events = _frame(self.events, EVENT_COLUMNS, ("time_s", "payload_kg"))
        intervals = _frame(self.intervals, INTERVAL_COLUMNS, ("start_s", "end_s", "payload_kg"))
        order = sorted(
            range(len(intervals)), key=lambda i: (self.intervals[i][0], self.intervals[i][2])
        )
        intervals = intervals.iloc[order].reset_index(drop=True)
        return events, intervals


def _frame(
    rows: list[tuple[Any, ...]], columns: tuple[str, ...], floats: tuple[str, ...]
) -> pd.DataFrame:
    """A DataFrame built column by column from row tuples (string columns of dtype object:
    no conversion cost; Parquet stores them as strings)."""
    import numpy as np
    import pandas as pd

    cols = list(zip(*rows, strict=True)) if rows else [() for _ in columns]
    data: dict[str, Any] = {}
    for name, values in zip(columns, cols, strict=True):
        if name in floats:
            data[name] = np.asarray(values, dtype=float)
        else:
            arr = np.empty(len(values), dtype=object)
            arr[:] = values
            data[name] = pd.Series(arr, dtype=object, copy=False)
    return pd.DataFrame(data, columns=list(columns))
