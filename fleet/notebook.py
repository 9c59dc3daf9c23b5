"""The Python API for notebooks and scripts: scenarios and studies as objects, runs as frames.

Load a scenario from its file or build it from a mapping, change it with dotted keys (the keys of
a study's ``set`` and ``sweep``), run it, read its frames and KPIs; the same for a study::

    import fleet

    scenario = fleet.load_scenario("experiments/default.yaml")
    bigger = scenario.with_changes({"fleet.agvs.rbk": 8, "horizon_s": 4 * 3600})
    run = fleet.run(bigger, seed=7)
    run.kpis              # kpi, value, unit, label
    run.intervals         # one row per AGV state interval
    run.save("results/eight-agvs")

A changed scenario is validated again through the same models as its file (a key that does not
exist, or a value the scenario rules reject, is an :class:`fleet.errors.InputFileError` naming
the file and the key), so nothing can be changed that a file could not hold.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleet.errors import InputFileError

if TYPE_CHECKING:
    import pandas as pd

    from fleet.analytic import FleetEstimate
    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.sim import RunResult
    from fleet.study.experiment import Experiment
    from fleet.study.runner import StudyResult

DEFAULT_CACHE = Path(".cache") / "routes.sqlite"
MAPPING_FILE = "(mapping).yaml"
"""The file name errors give for a scenario or study built from a mapping (in its folder)."""


def load_scenario(source: str | Path | Mapping[str, Any], *, folder: str | Path = ".") -> Scenario:
    """A validated scenario from a YAML file, or from a mapping of the same keys.

    Parameters
    ----------
    source : path or mapping
        The scenario file, or its content as a mapping.
    folder : path
        For a mapping: the folder its relative files (``layout``, ``fleet.vehicles_file``,
        release CSVs) are found from (default: the working directory).
    """
    from fleet.scenario import load_scenario as load_file
    from fleet.scenario import scenario_from_data

    if isinstance(source, Mapping):
        return scenario_from_data(copy.deepcopy(dict(source)), Path(folder) / MAPPING_FILE)
    return load_file(source)


def scenario_with_changes(scenario: Scenario, changes: Mapping[str, Any]) -> Scenario:
    """A copy of ``scenario`` with dotted-key changes, validated like its file.

    Parameters
    ----------
    scenario : Scenario
        The scenario to start from (unchanged).
    changes : mapping
        Dotted key -> new value, e.g. ``{"fleet.agvs.rbk": 8, "dispatching": "assignment",
        "part_types.housing.routing[0].time.mode_s": 50}``. Each key must exist in the
        validated scenario (defaults included).
    """
    from fleet.scenario import scenario_from_data
    from fleet.study.experiment import _has_path, _set_path, _split

    data = scenario.spec.model_dump()
    if scenario.spec.name is None:
        data["name"] = scenario.name
    for key, value in changes.items():
        parts = _split(scenario.path, key, key)
        if not _has_path(data, parts):
            raise InputFileError(scenario.path, key, "no such key in the scenario")
        _set_path(data, parts, copy.deepcopy(value))
    return scenario_from_data(data, scenario.path)


@dataclass(frozen=True)
class Run:
    """A finished run: the scenario, its route table and the simulation's records.

    Attributes
    ----------
    scenario : Scenario
    routes : RouteTable
        The planned (or cached) routes the run drove.
    result : RunResult
        The records and KPIs (:class:`fleet.sim.RunResult`).
    """

    scenario: Scenario
    routes: RouteTable
    result: RunResult

    @property
    def events(self) -> pd.DataFrame:
        """The event log (:data:`fleet.sim.EVENT_COLUMNS`)."""
        return self.result.events

    @property
    def intervals(self) -> pd.DataFrame:
        """One row per AGV state interval (:data:`fleet.sim.INTERVAL_COLUMNS`)."""
        return self.result.agv_intervals

    @property
    def kpis(self) -> pd.DataFrame:
        """The KPIs: ``kpi, value, unit, label`` (as ``kpis.csv``)."""
        return self.result.kpi_table()

    def kpi(self, name: str) -> float:
        """One KPI's value, in its stored unit (``kpis.csv``)."""
        if name not in self.result.kpis:
            known = ", ".join(sorted(k for k in self.result.kpis if "." not in k))
            raise KeyError(f"no KPI {name!r} (known: {known})")
        return self.result.kpis[name]

    def estimate(self) -> FleetEstimate:
        """The analytic fleet-size estimate of the scenario (:mod:`fleet.analytic`)."""
        from fleet.analytic import estimate_fleet

        return estimate_fleet(self.scenario, self.routes)

    def report(self) -> str:
        """The table ``fleet run`` prints."""
        from fleet.commands.run import summary_text

        return summary_text(self.scenario, self.routes, self.result, self.estimate())

    def save(self, folder: str | Path, *, dashboard: bool = True) -> Path:
        """Write the results folder ``fleet run`` writes (dashboard included) and return it."""
        from fleet.commands.run import write_results

        return write_results(
            Path(folder),
            self.scenario,
            self.routes,
            self.result,
            self.estimate(),
            dashboard=dashboard,
        )


def run(
    scenario: Scenario,
    *,
    seed: int | None = None,
    cache: str | Path | None = DEFAULT_CACHE,
    workers: int | None = None,
) -> Run:
    """Plan the scenario's routes (through the route cache) and simulate it.

    Parameters
    ----------
    scenario : Scenario
    seed : int, optional
        The run's seed (default: the scenario's).
    cache : path, optional
        The route cache (default ``.cache/routes.sqlite`` under the working directory).
    workers : int, optional
        Route-planning processes for routes missing from the cache (default: the CPU count).
    """
    from fleet.routes import build_route_table
    from fleet.sim import run_scenario

    table = build_route_table(scenario, cache_path=cache, workers=workers)
    return Run(scenario, table, run_scenario(scenario, table, seed))


@dataclass(frozen=True)
class Study:
    """A validated study: its ``study:`` mapping and the grid it expands to.

    Attributes
    ----------
    data : dict
        The study file's content (``{"study": {...}}``).
    path : Path
        The file it came from (for a mapping: ``MAPPING_FILE`` in its folder); relative files are
        found from its folder.
    experiment : Experiment
        The expanded grid (:class:`fleet.study.Experiment`).
    """

    data: dict[str, Any]
    path: Path
    experiment: Experiment

    @property
    def configurations(self) -> pd.DataFrame:
        """One row per configuration: its index, label and swept values."""
        import pandas as pd

        rows = [
            {"configuration": c.index, "label": c.label, **dict(c.values)}
            for c in self.experiment.configurations
        ]
        return pd.DataFrame(rows)

    def with_changes(self, changes: Mapping[str, Any]) -> Study:
        """A copy with keys of the ``study:`` mapping replaced (``replications``, ``seed``,
        ``horizon_s``, ``warmup_s``, ``set``, ``sweep``, ``scenario``, ``name``), validated again
        (a sweep over a key the scenario lacks is an error naming it)."""
        data = copy.deepcopy(self.data)
        for key, value in changes.items():
            data["study"][key] = copy.deepcopy(value)
        return _study(data, self.path)

    def run(
        self,
        results: str | Path = "results",
        *,
        workers: int = 1,
        cache: str | Path | None = DEFAULT_CACHE,
        resume: bool = False,
    ) -> StudyResult:
        """Run every replication of every configuration and write ``results/<name>/``.

        Returns the :class:`fleet.study.StudyResult`, whose ``runs`` (one row per run) and
        ``summary`` (mean and 95% interval per configuration and KPI) are frames. ``workers``
        1 runs in this process; more use local processes (same results either way).
        """
        from fleet.study.engine import Backend
        from fleet.study.runner import run_study

        backend = Backend("serial") if workers == 1 else Backend("processes", workers=workers)
        return run_study(
            self.experiment,
            backend,
            Path(results),
            resume=resume,
            cache_path=None if cache is None else Path(cache),
        )


def _study(data: dict[str, Any], path: Path) -> Study:
    from fleet.study.experiment import experiment_from_data

    return Study(data, path, experiment_from_data(copy.deepcopy(data), path))


def load_study(source: str | Path | Mapping[str, Any], *, folder: str | Path = ".") -> Study:
    """A validated study from a study file or a mapping of the same content.

    Parameters
    ----------
    source : path or mapping
        The study file, or ``{"study": {...}}`` (the ``study:`` key may be left out).
    folder : path
        For a mapping: the folder its ``scenario`` file and other relative files are found from.
    """
    from fleet.vehicles import read_yaml

    if isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
        if "study" not in data:
            data = {"study": data}
        return _study(data, Path(folder) / MAPPING_FILE)
    path = Path(source)
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise InputFileError(path, "study", "a study file must hold a 'study:' mapping")
    return _study(raw, path)
