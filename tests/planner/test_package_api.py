"""The planner's packages: each exports a short, explicit public API, in the order the data flows.

The names are fixed here so that moving code between modules cannot silently drop or add one.
"""

import importlib

import pytest

API = {
    "planner.geometry": {
        "CircleObstacle",
        "CollisionReport",
        "Footprint",
        "PolygonObstacle",
        "SpeedZone",
        "World",
        "ZoneMap",
        "check_trajectory",
        "pose_collisions",
        "pose_obstacles",
    },
    "planner.timing": {
        "FeasibilityReport",
        "MinTimeResult",
        "PlannerSettings",
        "Trajectory",
        "check_feasibility",
        "solve_min_time",
    },
    "planner.search": {"LowerBound", "RouteResult", "RouteSettings", "lower_bound", "plan_route"},
    "planner.vehicle": {
        "GRAVITY_MPS2",
        "DynamicsSamples",
        "Vehicle",
        "dynamics_from_derivatives",
        "evaluate_dynamics",
        "rbk",
        "traction_energy_j",
    },
}


@pytest.mark.parametrize("package", sorted(API))
def test_public_names(package: str) -> None:
    module = importlib.import_module(package)
    assert set(module.__all__) == API[package]
    for name in module.__all__:
        assert hasattr(module, name), name


def test_every_planner_module_is_importable_on_its_own() -> None:
    """No import cycle between the subpackages, whichever module is imported first."""
    import subprocess
    import sys
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    import planner

    root = Path(planner.__file__).parent
    modules = [
        "planner." + ".".join(p.relative_to(root).with_suffix("").parts)
        for p in sorted(root.rglob("*.py"))
        if p.name != "__init__.py"
    ]
    code = "import importlib, sys\nfor m in sys.argv[1:]:\n    importlib.import_module(m)\n"

    def imported(module: str) -> str:
        """Why a fresh interpreter failed to import ``module`` alone ('' if it did not)."""
        done = subprocess.run([sys.executable, "-c", code, module], capture_output=True, text=True)
        return "" if done.returncode == 0 else f"{module}: {done.stderr[-400:]}"

    # One interpreter per module, a few at a time: each spends most of its 3-5 s importing
    # numpy, scipy, casadi and numba from disk, one after the other they took 3 minutes.
    with ThreadPoolExecutor(max_workers=4) as pool:
        failures = [why for why in pool.map(imported, modules) if why]
    assert len(modules) > 40 and not failures, failures


_HINT = """
import numpy
try:
    from numpy._core.multiarray import _get_madvise_hugepage
except ImportError:
    from numpy.core.multiarray import _get_madvise_hugepage
before = _get_madvise_hugepage()
import planner
print(before, _get_madvise_hugepage())
"""


def test_importing_the_planner_turns_numpys_huge_page_hint_off_unless_the_user_chose() -> None:
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    done = subprocess.run(
        [sys.executable, "-c", _HINT], capture_output=True, text=True, check=True, env=env
    )
    assert done.stdout.split()[1] == "False"  # whatever numpy chose for this kernel
    chosen = subprocess.run(
        [sys.executable, "-c", _HINT],
        capture_output=True,
        text=True,
        check=True,
        env={**env, "NUMPY_MADVISE_HUGEPAGE": "1"},
    )
    assert chosen.stdout.split() == ["True", "True"]  # the user's choice stands
