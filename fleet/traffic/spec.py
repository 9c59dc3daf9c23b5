"""The ``traffic:`` section of a scenario YAML."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class TrafficSpec(BaseModel):
    """Traffic management between AGVs (on by default).

    Example::

        traffic: {enabled: true, clearance_m: 0.1}

    Attributes
    ----------
    enabled : bool
        Reserve every trip in space and time; ``false`` lets AGVs drive through each other (the
        plain simulator, to measure what congestion costs).
    clearance_m : float
        Smallest gap kept between two AGV bodies (m).
    step_s : float
        Spacing of the departure times tried (s).
    lookahead_s : float
        How far ahead one search for a conflict-free departure looks (s).
    retry_s : float
        A blocked AGV searches again when another AGV's reservations change, or after this (s).
    max_wait_s : float
        The longest wait before a resolution (a detour through a free parking station, else a
        forced departure that the run reports) (s).
    spacing_m : float
        Largest motion of any footprint point between two conflict-check samples (m). The
        reservations keep ``clearance_m + spacing_m`` between the bodies at the samples
        (:attr:`kept_gap_m`), so between two samples, where each body moves at most
        ``spacing_m / 2`` from the nearer one, they keep at least ``clearance_m``.
    coarse_m : float
        Sample spacing (m of footprint motion) of the cheap superset of conflicting departures
        that the search for a departure starts from (every departure it finds is checked at
        ``spacing_m``; a coarser superset only costs a later departure where a free gap lies
        deep inside it).
    holding : bool
        Trips may stop on the way at the layout's holding points (stations of kind ``holding``)
        that their route passes over (:mod:`fleet.traffic.holding`); ``false``: an AGV waits only
        at the start of its trip.
    hold_radius_m : float
        A route passes over a holding point when its CG path comes this close to it (m) ...
    hold_heading_rad : float
        ... driving within this angle of the holding point's heading (rad).
    max_holds : int
        Most holding points per trip (each adds up to two legs to the route table).
    request_ahead_s : float
        A moving AGV requests the leg after its holding point this long before it arrives there
        (s); it stops there only if that leg is taken.
    """

    # strict numbers (no bool or string), all finite; the bounds on the times keep the departure
    # search and the retries of a run finite (a 1e-9 s step would ask for 1e11 departures)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    enabled: bool = True
    clearance_m: float = Field(default=0.1, ge=0.0, le=2.0)
    step_s: float = Field(default=0.5, ge=0.01, le=60.0)
    lookahead_s: float = Field(default=120.0, gt=0.0, le=3600.0)
    retry_s: float = Field(default=30.0, ge=0.1, le=3600.0)
    max_wait_s: float = Field(default=600.0, gt=0.0, le=86400.0)
    spacing_m: float = Field(default=0.05, gt=0.0, le=0.2)
    coarse_m: float = Field(default=1.0, gt=0.0, le=5.0)
    holding: bool = True
    hold_radius_m: float = Field(default=1.0, gt=0.0, le=5.0)
    hold_heading_rad: float = Field(default=0.35, gt=0.0, le=1.6)
    max_holds: int = Field(default=2, ge=0, le=6)
    request_ahead_s: float = Field(default=3.0, ge=0.0, le=600.0)

    @property
    def kept_gap_m(self) -> float:
        """The gap the reservations keep between bodies at their samples (m): the clearance plus
        the sampling margin ``spacing_m``."""
        return self.clearance_m + self.spacing_m
