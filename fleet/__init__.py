"""The plant: layouts, scenarios, the SimPy model, metrics, experiments, dashboards, the command.

The notebook API (:mod:`fleet.notebook`) is importable from here: ``fleet.load_scenario``,
``fleet.run``, ``fleet.load_study`` and their ``Run`` and ``Study`` objects. They are imported on
first use, so that ``import fleet`` (and the ``fleet`` command) stay fast.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fleet.notebook import Run, Study, load_scenario, load_study, run

__all__ = ["Run", "Study", "load_scenario", "load_study", "run"]


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module 'fleet' has no attribute {name!r}")
    value = getattr(importlib.import_module("fleet.notebook"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
