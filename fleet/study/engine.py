"""Where a study's tasks run: in this process, in local worker processes, or on a Dask cluster.

Every phase of a study (planning routes, running replications) is a map of a pure function
``fn(task, context) -> result`` over a list of tasks. The context (scenarios, route tables: the
large, shared part) travels to each worker once, not once per task:

- ``serial``: a plain loop in this process;
- ``processes``: a :class:`concurrent.futures.ProcessPoolExecutor` whose initializer receives the
  context once per worker; workers are forked from a ``forkserver`` that has already imported the
  simulator, so a worker starts in milliseconds;
- ``dask``: a :class:`distributed.Client` (an existing scheduler's address, or a ``LocalCluster``
  of processes); the context is scattered to every worker once (``broadcast=True``) and tasks
  refer to it. A ``LocalCluster``'s workers are forked from the same preloaded forkserver (instead
  of Dask's default ``spawn``, where each worker imports Dask, then the simulator on its first
  task, and takes most of a second to shut down).

Opening an :class:`Engine` starts its workers in the background (the forkserver imports the
simulator, a Dask cluster starts in a thread) and returns at once, so a caller that opens it first
overlaps the start-up with its own imports, file loading and route tables; :meth:`Engine.map`
waits for the workers only when it needs them.

Results come back as they finish (the caller writes each one at once); their values never depend on
the backend, the number of workers or the completion order.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)
from contextlib import AbstractContextManager
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Literal, TypeVar

from fleet.errors import FleetError

T = TypeVar("T")
R = TypeVar("R")
TaskFn = Callable[[T, Any], R]

#: Modules a forkserver imports once, so that forked workers start with them loaded.
PRELOAD = ("numpy", "pandas", "simpy", "fleet.sim", "fleet.routes", "fleet.study.tasks")
#: What a forkserver for Dask workers imports as well.
DASK_PRELOAD = (*PRELOAD, "distributed")


@dataclass(frozen=True)
class Backend:
    """How to execute a study.

    Attributes
    ----------
    kind : {"serial", "processes", "dask"}
    workers : int
        Worker processes for ``processes`` (>= 1); ignored otherwise.
    address : str | None
        For ``dask``: a scheduler address (``tcp://host:8786``) or ``"local"`` for a
        ``LocalCluster(n_workers=2, processes=True, threads_per_worker=1)``.
    """

    kind: Literal["serial", "processes", "dask"] = "serial"
    workers: int = 1
    address: str | None = None

    def __post_init__(self) -> None:
        if self.kind == "processes" and self.workers < 1:
            raise FleetError(f"--workers must be >= 1, got {self.workers}")
        if self.kind == "dask" and not self.address:
            raise FleetError("a Dask backend needs a scheduler address or 'local'")


class Engine(AbstractContextManager["Engine"]):
    """An open backend: :meth:`map` runs tasks and yields ``(task, result)`` as each finishes.

    Opening it starts the workers in the background and returns at once (see the module doc); an
    error while starting them (an unreachable Dask scheduler) is raised by the first :meth:`map`.
    """

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self._mp_context: Any = None
        self._starter: ThreadPoolExecutor | None = None
        self._dask: Future[tuple[Any, Any]] | None = None
        if backend.kind == "processes":
            self._mp_context = _process_context(PRELOAD)
        elif backend.kind == "dask":
            address = backend.address or "local"
            if address == "local":
                self._mp_context = _process_context(DASK_PRELOAD)
            self._starter = ThreadPoolExecutor(1, thread_name_prefix="fleet-dask-start")
            self._dask = self._starter.submit(_dask_client, address)

    def map(
        self, fn: Callable[[T, Any], R], tasks: Sequence[T], context: Any
    ) -> Generator[tuple[T, R], None, None]:
        """Run ``fn(task, context)`` for every task; yield ``(task, result)`` in completion order.

        ``fn`` must be a module-level function (it is pickled by reference). Closing the generator
        early (``contextlib.closing``; an exception in the caller, Ctrl-C) cancels the tasks not
        yet started.
        """
        if not tasks or self.backend.kind == "serial":
            return ((task, fn(task, context)) for task in tasks)
        if self.backend.kind == "processes":
            return _map_processes(fn, tasks, context, self.backend.workers, self._mp_context)
        return _map_dask(self.client(), fn, tasks, context)

    def client(self) -> Any:
        """The Dask client (waits until the cluster has started); None for other backends."""
        if self._dask is None:
            return None
        return self._dask.result()[0]

    def close(self) -> None:
        """Shut the Dask client and the local cluster it started (if any) down."""
        starting, self._dask = self._dask, None
        if starting is not None:
            if starting.exception() is None:
                client, cluster = starting.result()
                client.close()
                if cluster is not None:
                    cluster.close()
        if self._starter is not None:
            self._starter.shutdown(wait=True)
            self._starter = None

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# --- local processes -------------------------------------------------------------------------

_WORKER_CONTEXT: dict[str, Any] = {}  # set once per worker process by _install_context


def _install_context(context: Any, parent_pid: int) -> None:
    _WORKER_CONTEXT["context"] = context
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()


def _exit_with_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """End this worker when the study process is gone (killed): no orphans left computing.

    A pool's workers hold both ends of its call queue, so they never see it close by themselves.
    """
    while True:
        time.sleep(period_s)
        try:
            os.kill(parent_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:  # the pid was reused by another user's process
            os._exit(1)


def _call_in_worker(fn: Callable[[Any, Any], Any], task: Any) -> Any:
    return fn(task, _WORKER_CONTEXT["context"])


#: One thread per worker for the numeric libraries (as Dask's nanny sets them): the workers are the
#: parallelism; threads inside each would only compete for the same cores.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _process_context(preload: Sequence[str]) -> Any:
    """A forkserver context whose server imports ``preload`` single-threaded.

    Starting the server returns at once; it imports ``preload`` in the background, and the first
    worker it forks waits for that. The server is shared by the whole process: when it is already
    running (an earlier engine), its modules stay as they are.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    from multiprocessing import forkserver

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        forkserver.ensure_running()  # the server (and every worker forked from it) keeps this env
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return ctx


def _map_processes(
    fn: Callable[[T, Any], R], tasks: Sequence[T], context: Any, workers: int, mp_context: Any
) -> Generator[tuple[T, R], None, None]:
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)),
        mp_context=mp_context,
        initializer=_install_context,
        initargs=(context, os.getpid()),
    )
    try:
        pending: dict[Future[Any], T] = {
            pool.submit(_call_in_worker, fn, task): task for task in tasks
        }
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                task = pending.pop(future)
                yield task, future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# --- Dask --------------------------------------------------------------------------------------


def _dask_client(address: str) -> tuple[Any, Any]:
    """A client of the scheduler at ``address``, or of a new ``LocalCluster`` (and the cluster)."""
    import dask
    from distributed import Client, LocalCluster

    if address == "local":
        # Workers forked from the preloaded forkserver (see the module doc), without Dask's
        # statistical profiler (a thread sampling each worker's stack every 10 ms: about 2% of a
        # run's CPU, measured; a study never reads the profiles).
        forkserver = "forkserver" in multiprocessing.get_all_start_methods()
        config = {
            "distributed.worker.multiprocessing-method": "forkserver" if forkserver else "spawn",
            "distributed.worker.profile.enabled": False,
        }
        with dask.config.set(config):
            cluster = LocalCluster(
                n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
            )
        return Client(cluster), cluster
    try:
        return Client(address, timeout="10s"), None
    except (OSError, TimeoutError) as exc:
        raise FleetError(f"cannot reach the Dask scheduler at {address}: {exc}") from None


def _map_dask(
    client: Any, fn: Callable[[T, Any], R], tasks: Sequence[T], context: Any
) -> Generator[tuple[T, R], None, None]:
    from distributed import as_completed

    shared = client.scatter(context, broadcast=True, hash=False)
    futures = client.map(fn, list(tasks), context=shared, pure=False)
    owner = {future.key: task for future, task in zip(futures, tasks, strict=True)}
    try:
        # with_results: finished results are gathered as they arrive, not one request per future.
        for future, result in as_completed(futures, with_results=True):
            yield owner[future.key], result
    finally:
        client.cancel(futures)
        client.cancel([shared])
