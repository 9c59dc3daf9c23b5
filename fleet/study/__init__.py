"""Studies: a scenario swept over a grid of changes, replicated with common random numbers.

Flow: :func:`load_experiment` (study YAML -> configurations and replication seeds) ->
:func:`run_study` (route tables through the cache, then every run on a :class:`Backend`, each run
written to ``runs/`` as it finishes, resumable) -> the tidy runs table and the summary table with
95% intervals (:mod:`fleet.study.results`) -> :func:`compare_configurations` (paired CRN
differences) and :func:`fleet_size_curve` (simulation beside the analytic estimate).

The names below are imported from their modules on first use, so that a worker process that needs
only :mod:`fleet.study.tasks` (or a command that needs only :mod:`fleet.study.engine`) does not
import SciPy's statistics, YAML and the tables code with the package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fleet.study.compare import Comparison, compare_configurations, comparison_frame
    from fleet.study.curve import erlang_c_wait_s, fleet_size_curve
    from fleet.study.engine import Backend, Engine
    from fleet.study.experiment import (
        Configuration,
        Experiment,
        load_experiment,
        replication_seed,
    )
    from fleet.study.results import runs_table, summary_table
    from fleet.study.runner import StudyResult, run_study
    from fleet.study.stats import Interval, mean_ci, paired_difference_ci, welch_difference_ci
    from fleet.study.tasks import RunContext, RunRecord, RunTask, run_replication

#: Public name -> the module that defines it.
_WHERE = {
    "Backend": "engine",
    "Comparison": "compare",
    "Configuration": "experiment",
    "Engine": "engine",
    "Experiment": "experiment",
    "Interval": "stats",
    "RunContext": "tasks",
    "RunRecord": "tasks",
    "RunTask": "tasks",
    "StudyResult": "runner",
    "compare_configurations": "compare",
    "comparison_frame": "compare",
    "erlang_c_wait_s": "curve",
    "fleet_size_curve": "curve",
    "load_experiment": "experiment",
    "mean_ci": "stats",
    "paired_difference_ci": "stats",
    "replication_seed": "experiment",
    "run_replication": "tasks",
    "run_study": "runner",
    "runs_table": "results",
    "summary_table": "results",
    "welch_difference_ci": "stats",
}

__all__ = [
    "Backend",
    "Comparison",
    "Configuration",
    "Engine",
    "Experiment",
    "Interval",
    "RunContext",
    "RunRecord",
    "RunTask",
    "StudyResult",
    "compare_configurations",
    "comparison_frame",
    "erlang_c_wait_s",
    "fleet_size_curve",
    "load_experiment",
    "mean_ci",
    "paired_difference_ci",
    "replication_seed",
    "run_replication",
    "run_study",
    "runs_table",
    "summary_table",
    "welch_difference_ci",
]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use (PEP 562)."""
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'fleet.study' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"fleet.study.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
