"""The SQP's per-interval row function as machine code, compiled once per machine.

The minimum-time NLP maps one function over its intervals: the k samples' rows of an interval
and their derivatives (:func:`planner.timing.nlp_blocks.interval_function`). In CasADi's
virtual machine that function is about two thirds of an SQP iteration. Here CasADi generates
its C code, the machine's C compiler builds it once (about 6 s at 12 samples; the library is
kept under a name that hashes the code, the compiler and its flags, so a changed function gets a
new one) and every later process loads it. The compiled function computes the same operations in
the same order: the routes are the same to the bit (checked on every interval time of 80 cell
routes, and by the tests), only faster.

Where no C compiler is found (``CC``, else ``cc``, ``gcc``), or ``FLEET_COMPILE=0``, the solver
keeps the virtual machine (the same routes, slower); a compiler that fails is reported with a
warning and the virtual machine is used.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any

import casadi as ca

#: Compiler flags: -O2 builds the 12-sample function in about 6 s (-O1: 2.2 s) and runs it
#: enough faster to take 4 % off a zoned route's compute (40 cell pairs: mean 143.5 -> 137.5
#: ms, the same routes to the bit); no -ffast-math (it would reorder the arithmetic).
FLAGS = ("-shared", "-fPIC", "-O2")


def compiler() -> str | None:
    """The C compiler to use, or None (none found, or ``FLEET_COMPILE=0``)."""
    if os.environ.get("FLEET_COMPILE", "1") == "0":
        return None
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


def cache_dir() -> Path:
    """Where the compiled libraries are kept: ``FLEET_COMPILED_DIR``, else the user's cache."""
    given = os.environ.get("FLEET_COMPILED_DIR")
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fleet" / "compiled"


@functools.cache
def compiled(fn: Any) -> Any | None:
    """``fn`` (an SX function) loaded from machine code, or None where none can be built.

    The library is built under a lock (two processes that start together build it once) into a
    temporary name, then renamed into place.
    """
    cc = compiler()
    if cc is None:
        return None
    name = fn.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(fn)
    source = gen.dump()
    version = str(getattr(ca, "__version__", ""))
    key = hashlib.sha256("\0".join([source, cc, *FLAGS, version]).encode()).hexdigest()
    folder = cache_dir()
    library = folder / f"{name}-{key[:16]}.so"
    try:
        if not library.exists():
            folder.mkdir(parents=True, exist_ok=True)
            with _locked(folder / f"{name}-{key[:16]}.lock"):
                if not library.exists():
                    _build(cc, source, library)
    except (OSError, subprocess.CalledProcessError) as exc:
        warnings.warn(
            f"the planner's row function could not be compiled ({exc}); the solver uses "
            "CasADi's virtual machine (the same routes, slower)",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    # The solver takes the rows' Jacobian from the function itself (its second output), never
    # by differentiating it; CasADi builds the Lagrangian's gradient at construction all the
    # same, which needs derivatives to exist: finite differences, for a function never called
    # (the solver computes no multipliers of the bounds, see min_time_model).
    return ca.external(name, str(library), {"enable_fd": True})


@contextlib.contextmanager
def _locked(path: Path) -> Any:
    with open(path, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _build(cc: str, source: str, library: Path) -> None:
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        c_file = Path(tmp) / "rows.c"
        c_file.write_text(source)
        built = Path(tmp) / library.name
        subprocess.run([cc, *FLAGS, str(c_file), "-o", str(built)], check=True, capture_output=True)
        os.replace(built, library)
