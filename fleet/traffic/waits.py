"""What traffic management records of a run: one row per wait, and what it did in words."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

WAIT_COLUMNS = (
    "agv",
    "from_station",
    "to_station",
    "payload_kg",
    "request_s",
    "departure_s",
    "delay_s",
    "waits_on",
    "resolution",
    "place",
    "trip",
)
"""Columns of the wait records, one row per wait of a trip: ``from_station`` and ``to_station``
are the trip's ends; ``place`` is where the AGV waited (its start station or a holding point on
the way); ``request_s`` is when it asked to leave there (s), ``departure_s`` when it left (s);
``waits_on`` joins the names of the AGVs it waited on with commas; ``resolution`` is ``departed``
(a conflict-free slot came), ``detour`` (drove to a parking station first), ``cycle`` (left in the
order that broke a cycle of waits) or ``forced``; ``trip`` numbers the trips of the run (a trip
that waits at its start and at a holding point has two rows with one number)."""

TRAVEL_STATES = ("travel_empty", "travel_loaded", "parking")


def waits_frame(rows: list[tuple[Any, ...]]) -> pd.DataFrame:
    """The wait records (tuples in the order of :data:`WAIT_COLUMNS`) as a typed frame."""
    import pandas as pd

    waits = pd.DataFrame.from_records(rows, columns=list(WAIT_COLUMNS))
    return waits.astype(
        {
            "payload_kg": float,
            "request_s": float,
            "departure_s": float,
            "delay_s": float,
            "trip": int,
        }
    )


@dataclass(frozen=True)
class TrafficRecord:
    """What traffic management did in one run.

    Attributes
    ----------
    waits : DataFrame
        One row per wait, columns :data:`WAIT_COLUMNS`.
    messages : tuple of str
        Deadlocks resolved, forced departures and AGVs that started on top of each other, in
        words.
    n_trips : int
        Trips reserved (delayed or not; the legs of a trip count once).
    clearance_m : float
        The clearance kept (m).
    holding_points : tuple of str
        The layout's holding points (a travel interval leaving one continues a trip).
    n_holds : int
        Stops on the way: a moving AGV that reached a holding point and found its next leg
        taken.
    n_deadlocks : int
        Cycles of waits resolved (by a detour or by reserving the cycle's trips in an order
        that lets every AGV of it leave).
    """

    waits: pd.DataFrame
    messages: tuple[str, ...]
    n_trips: int
    clearance_m: float
    holding_points: tuple[str, ...] = ()
    n_holds: int = 0
    n_deadlocks: int = 0

    @property
    def n_forced(self) -> int:
        return int((self.waits["resolution"] == "forced").sum()) if len(self.waits) else 0
