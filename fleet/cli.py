"""The ``fleet`` command: one sub-command per module of :mod:`fleet.commands`.

Each command module exposes ``register(subparsers)``, which adds its parser and sets ``handler``
(a function of the parsed arguments returning the exit code). Modules keep heavy imports inside the
handler so that ``fleet --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import os
import sys
from collections.abc import Sequence
from typing import TextIO

from fleet.errors import USER_ERRORS

COMMAND_MODULES = (
    "fleet.commands.plan",
    "fleet.commands.bench",
    "fleet.commands.run",
    "fleet.commands.study",
    "fleet.commands.compare",
    "fleet.commands.dashboard",
    "fleet.commands.traffic",
    "fleet.commands.layout",
)


def _version() -> str:
    """The installed package's version (``pyproject.toml``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("agv-fleet-sim")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fleet",
        description="AGV fleet simulator with dynamics-aware minimum-time routes.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


class QuietPipe(io.TextIOBase):
    """Standard output that goes quiet when its reader leaves (``fleet study ... | head``).

    A closed pipe must not stop the command: its files (tables, dashboard) are still written and
    it exits as it would have; only the rest of its printing is dropped.
    """

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.closed_by_reader = False

    def write(self, text: str) -> int:
        if not self.closed_by_reader:
            try:
                self.stream.write(text)
            except BrokenPipeError:
                self._reader_left()
        return len(text)

    def flush(self) -> None:
        if not self.closed_by_reader:
            try:
                self.stream.flush()
            except BrokenPipeError:
                self._reader_left()

    def _reader_left(self) -> None:
        self.closed_by_reader = True
        # Python flushes the real stdout at exit too: point it at /dev/null, no second error.
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self.stream.fileno())
            os.close(devnull)

    def isatty(self) -> bool:
        return self.stream.isatty()

    def fileno(self) -> int:
        return self.stream.fileno()


def main(argv: Sequence[str] | None = None) -> int:
    stdout = sys.stdout
    sys.stdout = QuietPipe(stdout)
    try:
        return _run(argv)
    finally:
        sys.stdout.flush()
        sys.stdout = stdout


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.handler(args))
    except USER_ERRORS as exc:
        # A user's mistake: a clear message and a non-zero exit, no traceback.
        print(f"fleet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # A path the command cannot read or write (permissions, a full disk, a file for a folder).
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"fleet {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fleet {args.command}: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
