"""Machines, parts and transport requests of the SimPy model.

A machine takes parts from its input buffer one at a time, processes them, and puts them into its
output buffer; when the output buffer is full the finished part stays on the machine, which is
blocked until an AGV picks a part up. A part in the output buffer (or at its source) raises a
transport request to its next stop.

A machine with breakdowns alternates between up (an ``uptime`` draw, in clock time or in processing
time) and down (a ``repair`` draw), from its own random stream. A failure during an operation
interrupts it and the operation resumes with its remaining time after the repair (a failure due
exactly at an operation's end comes before its finish); a machine that is down starts no new part,
while AGVs still deliver to and collect from its buffers.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import simpy

from fleet.distributions import Sampler

if TYPE_CHECKING:
    from fleet.sim.records import Recorder


@dataclass(eq=False)
class Part:
    """A part flowing through the cell (mutable simulation state)."""

    id: str
    part_type: str
    mass_kg: float
    released_s: float
    stops: list[tuple[str, str]]  # (drop-off station, pick-up station) per stop, source first
    machines: list[str | None]  # machine name per stop (None at source and sink)
    samplers: list[Sampler | None]  # processing time per stop
    stop: int = 0  # index of the stop the part is at


@dataclass(frozen=True)
class Breakdowns:
    """How a machine fails: up-time and repair-time draws, their stream, and what the up time
    counts (clock time, or processing time only)."""

    uptime: Sampler
    repair: Sampler
    rng: np.random.Generator
    processing_time: bool = False


@dataclass(eq=False)
class Request:
    """A transport request of one part between two stations (mutable simulation state)."""

    id: str
    part: Part
    pickup: str
    dropoff: str
    created_s: float
    source_machine: Machine | None
    target_machine: Machine | None
    agv: str = ""
    picked_s: float = float("nan")
    reserved: bool = field(default=False)


class Machine:
    """One machine with finite input and output buffers (slot counts, not SimPy stores)."""

    def __init__(
        self,
        env: simpy.Environment,
        name: str,
        input_station: str,
        output_station: str,
        input_buffer: int,
        output_buffer: int,
        rng: np.random.Generator,
        recorder: Recorder,
        on_output: Callable[[Part, Machine], None],
        on_input_slot: Callable[[Machine], None],
        breakdowns: Breakdowns | None = None,
    ) -> None:
        self.env = env
        self.name = name
        self.input_station = input_station
        self.output_station = output_station
        self.input_capacity = input_buffer
        self.output_capacity = output_buffer
        self.rng = rng
        self.rec = recorder
        self._on_output = on_output
        self._on_input_slot = on_input_slot
        self.queue: deque[Part] = deque()  # parts in the input buffer
        self.reserved_inputs = 0  # input slots promised to AGVs on their way
        self.output_count = 0  # parts in the output buffer
        self._part_arrived: simpy.Event | None = None
        self._output_freed: simpy.Event | None = None
        self._slot_waiters: deque[simpy.Event] = deque()
        self.down = False
        self._processing = False  # in an operation's timeout (a failure interrupts it)
        self._repaired: simpy.Event | None = None  # fires when a down machine is up again
        self._wear = breakdowns if breakdowns is not None and breakdowns.processing_time else None
        self._to_failure = math.inf  # processing time left before the next wear failure (s)
        if self._wear is not None:
            self._to_failure = self._wear.uptime(self._wear.rng)
        self.process = env.process(self._run())
        if breakdowns is not None and self._wear is None:
            env.process(self._clock_breakdowns(breakdowns))

    # --- input side -----------------------------------------------------------------------
    def input_free(self) -> int:
        """Input slots neither occupied nor promised to an AGV."""
        return self.input_capacity - len(self.queue) - self.reserved_inputs

    def acquire_input_slot(self) -> simpy.Event:
        """An event that fires once an input slot is reserved for the caller's part."""
        ev = self.env.event()
        if self.input_free() > 0:
            self.reserved_inputs += 1
            ev.succeed()
        else:
            self._slot_waiters.append(ev)
        return ev

    def put(self, part: Part) -> None:
        """An AGV drops a part into its reserved input slot."""
        self.reserved_inputs -= 1
        self.queue.append(part)
        if self._part_arrived is not None:
            ev, self._part_arrived = self._part_arrived, None
            ev.succeed()

    # --- output side ----------------------------------------------------------------------
    def take_output(self) -> None:
        """An AGV has loaded a part from the output buffer."""
        self.output_count -= 1
        if self._output_freed is not None:
            ev, self._output_freed = self._output_freed, None
            ev.succeed()

    def _clock_breakdowns(self, breakdowns: Breakdowns) -> Generator[simpy.Event, Any, None]:
        """Fail after each up time of the clock, interrupting an operation under way."""
        while True:
            yield self.env.timeout(breakdowns.uptime(breakdowns.rng))
            yield from self._down_for_repair(breakdowns, interrupt=self._processing)

    def _down_for_repair(
        self, breakdowns: Breakdowns, *, interrupt: bool = False
    ) -> Generator[simpy.Event, Any, None]:
        """Down now (interrupting the operation if asked), up again after a repair draw."""
        env, rec = self.env, self.rec
        self.down = True
        self._repaired = env.event()
        rec.machine_event(env.now, "down", self.name, self.input_station)
        if interrupt:
            self.process.interrupt("breakdown")
        yield env.timeout(breakdowns.repair(breakdowns.rng))
        self.down = False
        rec.machine_event(env.now, "up", self.name, self.input_station)
        self._repaired.succeed()

    def _operate(self, duration_s: float) -> Generator[simpy.Event, Any, None]:
        """Process for ``duration_s`` (s) of up time: a failure pauses it until the repair."""
        if self._wear is not None:
            yield from self._operate_wearing(duration_s, self._wear)
            return
        env = self.env
        remaining = duration_s
        while True:
            if self.down:
                assert self._repaired is not None
                yield self._repaired
            began = env.now
            self._processing = True
            try:
                yield env.timeout(remaining)
                self._processing = False
                return
            except simpy.Interrupt:
                self._processing = False
                remaining = max(0.0, remaining - (env.now - began))

    def _operate_wearing(
        self, duration_s: float, wear: Breakdowns
    ) -> Generator[simpy.Event, Any, None]:
        """Process for ``duration_s`` (s); the up time runs down only while processing."""
        env = self.env
        remaining = duration_s
        while remaining > self._to_failure:
            yield env.timeout(self._to_failure)
            remaining -= self._to_failure
            yield from self._down_for_repair(wear)
            self._to_failure = wear.uptime(wear.rng)
        yield env.timeout(remaining)
        self._to_failure -= remaining
        if self._to_failure <= 0.0:  # due exactly at the end: down before the finish
            yield from self._down_for_repair(wear)
            self._to_failure = wear.uptime(wear.rng)

    def _run(self) -> Generator[simpy.Event, Any, None]:
        env, rec = self.env, self.rec
        while True:
            if not self.queue:
                self._part_arrived = env.event()
                yield self._part_arrived
            if self.down:  # the part stays in the input buffer until the repair
                assert self._repaired is not None
                yield self._repaired
            part = self.queue.popleft()
            if self._slot_waiters:
                self.reserved_inputs += 1
                self._slot_waiters.popleft().succeed()
            self._on_input_slot(self)
            sampler = part.samplers[part.stop]
            assert sampler is not None
            rec.part_event(env.now, "start", part.id, part.part_type, self.input_station)
            yield from self._operate(sampler(self.rng))
            rec.part_event(env.now, "finish", part.id, part.part_type, self.input_station)
            while self.output_count >= self.output_capacity:
                self._output_freed = env.event()
                yield self._output_freed
            self.output_count += 1
            rec.part_event(env.now, "output", part.id, part.part_type, self.output_station)
            self._on_output(part, self)
