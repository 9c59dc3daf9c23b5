"""Large numpy allocations without the transparent-huge-page hint.

numpy asks Linux to back every allocation of 4 MiB or more with huge pages (``madvise``).
Where the kernel's huge-page defragmentation is ``madvise`` (a common default) and no huge page
is free, the first touch of such memory waits for a synchronous compaction instead of falling
back to small pages (numpy issue 31590). The route pipeline allocates many short-lived arrays of
that size (a route world's distance grid, the heading-aware fields of a large floor): on the
2-core machines the benchmarks run on, a route world's 23 MB grid took 140 ms to fill with the
hint and 18 ms without it. So the planner turns the hint off when it is imported, unless the
user chose with numpy's ``NUMPY_MADVISE_HUGEPAGE`` environment variable. Only the speed of
allocations changes, never a value.
"""

from __future__ import annotations

import os


def avoid_hugepage_stalls() -> bool:
    """Turn numpy's huge-page hint off (unless ``NUMPY_MADVISE_HUGEPAGE`` is set); whether it
    was on before. numpy keeps the switch in a private function (since 1.19, in
    ``numpy.core.multiarray``, in ``numpy._core.multiarray`` from 2.0): where neither has it,
    nothing changes."""
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return False
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy 1.x
        from numpy.core import multiarray  # type: ignore[no-redef]
    setter = getattr(multiarray, "_set_madvise_hugepage", None)
    if setter is None:
        return False
    return bool(setter(False))
