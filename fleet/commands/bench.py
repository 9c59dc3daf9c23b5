"""``fleet bench NAME``: benchmarks that print a table (medians over repeated runs).

Each benchmark lives in :mod:`fleet.bench` as a module exposing ``add_arguments(parser)`` and
``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

BENCHMARKS = {
    "trajectory": "fleet.bench.trajectory",
    "sim": "fleet.bench.sim",
    "study": "fleet.bench.study",
    "traffic": "fleet.bench.traffic",
    "routes": "fleet.bench.routes",
    "dashboard": "fleet.bench.dashboard",
}


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("bench", help="run a benchmark and print its table")
    names = parser.add_subparsers(dest="benchmark", required=True, metavar="NAME")
    for name, module_name in BENCHMARKS.items():
        sub = names.add_parser(name, help=f"benchmark: {name}")
        sub.set_defaults(handler=_runner(module_name), bench_module=module_name)
        _add_arguments_lazily(sub, module_name)


def _runner(module_name: str) -> Any:
    def run(args: argparse.Namespace) -> int:
        return int(importlib.import_module(module_name).run(args))

    return run


def _add_arguments_lazily(parser: argparse.ArgumentParser, module_name: str) -> None:
    module = importlib.import_module(module_name)
    module.add_arguments(parser)
