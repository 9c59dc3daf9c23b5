"""A persistent, content-keyed cache of planned routes in an SQLite file.

A route's key is the SHA-256 of a canonical JSON of everything that changes the planned result:
the floor and obstacles, the vehicle's parameters, the payload, the start and goal poses, the
planner's settings and the planner's version (:func:`route_key`). A layout in which one obstacle
moved by a centimetre therefore never reuses a stale route. The value is the route as a JSON
object (the trajectory JSON of ARCHITECTURE.md plus fields such as ``energy_j``, ``distance_m``
and ``status``).

The file is safe to share between processes: it runs in WAL mode with a busy timeout, every
write is one ``INSERT OR REPLACE`` transaction, and every operation uses its own short-lived
connection (nothing is shared across ``fork``). A file that is not an SQLite database, fails
``PRAGMA quick_check`` or has another schema version is moved aside (renamed with a
``.corrupt-<time>`` suffix) with a :class:`RouteCacheWarning`, and an empty cache is built in its
place. Checking and repairing on open is serialised between processes by an advisory lock on a
``<file>.lock`` next to the cache, so processes that find the same broken file rebuild it once.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import sqlite3
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from planner.errors import PlannerError

try:  # advisory lock around open-and-repair; POSIX only
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

CACHE_SCHEMA_VERSION = 1
"""Version of the table layout; a file with another version is moved aside and rebuilt."""

FLOAT_DIGITS = 12
"""Significant digits kept of every float in a key (a relative precision of about 1e-12)."""

_SQLITE_HEADER = b"SQLite format 3\x00"
_ROUTE_COLUMNS = ("key", "value", "created_at")

T = TypeVar("T")


class RouteCacheError(PlannerError):
    """The cache file cannot be used (unreadable, locked for too long, a value not JSON)."""


class RouteCacheWarning(UserWarning):
    """A cache file was unusable and has been moved aside and rebuilt."""


# ----------------------------------------------------------------------------------------- keys


def canonical(obj: Any) -> Any:
    """A JSON-ready, order-independent form of ``obj`` for hashing.

    Floats keep :data:`FLOAT_DIGITS` significant digits (``-0.0`` becomes ``0.0``, ``nan`` and
    ``inf`` become strings), and a float equal to an integer is written as that integer, so
    ``1`` and ``1.0`` give the same key. Objects are taken apart in this order: a ``to_dict()``
    method, a dataclass (its fields plus its class name), a mapping (keys as strings), a
    sequence or set (sets sorted), a numpy array or scalar, a shapely geometry (its GeoJSON
    mapping).

    Raises
    ------
    TypeError
        For an object none of these rules covers.
    """
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return _canonical_float(float(obj))
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return canonical(obj.tolist())
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict):
        return {"__type__": type(obj).__name__, **canonical(to_dict())}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        return {"__type__": type(obj).__name__, **out}
    if isinstance(obj, Mapping):
        return {str(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, set | frozenset):
        items = [canonical(v) for v in obj]
        return sorted(items, key=lambda v: json.dumps(v, sort_keys=True))
    if isinstance(obj, list | tuple):
        return [canonical(v) for v in obj]
    geo_interface = getattr(obj, "__geo_interface__", None)
    if geo_interface is not None:
        return canonical(geo_interface)
    raise TypeError(f"cannot build a cache key from a {type(obj).__name__}: {obj!r}")


def _canonical_float(x: float) -> float | int | str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    rounded = float(format(x, f".{FLOAT_DIGITS}g"))
    if rounded == 0.0:
        return 0
    if rounded.is_integer() and abs(rounded) < 2**53:
        return int(rounded)
    return rounded


def canonical_json(obj: Any) -> str:
    """Compact JSON of :func:`canonical` ``(obj)`` with sorted keys."""
    return json.dumps(canonical(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def route_key(**parts: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of the named parts of a route.

    Pass everything that changes the planned result, for example ``world=World(...)`` (or its
    ``content_hash()``), ``vehicle=vehicle`` (a :class:`~planner.vehicle.parameters.Vehicle`; its
    ``to_dict()`` is used), ``payload_kg=120.0``, ``start=(x, y, theta)``, ``goal=(x, y, None)``,
    ``settings=RouteSettings(...)`` and ``version="..."``. The names are part of the key.

    Returns
    -------
    str
        64 hexadecimal characters.
    """
    return hashlib.sha256(canonical_json(parts).encode("utf-8")).hexdigest()


# ---------------------------------------------------------------------------------------- cache


@dataclass(frozen=True)
class CacheStats:
    """Counts of one :class:`RouteCache` object's look-ups (this process only) and the file's size.

    Attributes
    ----------
    hits, misses : int
        Keys found and not found by ``get`` / ``get_many`` / ``plan_many``.
    writes : int
        Values written by this object.
    entries : int
        Routes stored in the file now (all processes).
    """

    hits: int
    misses: int
    writes: int
    entries: int

    @property
    def hit_rate(self) -> float:
        """Share of look-ups that hit (0 when there were none)."""
        total = self.hits + self.misses
        return self.hits / total if total else 0.0


class RouteCache:
    """Planned routes by content key, in an SQLite file shared safely between processes.

    Parameters
    ----------
    path : str or Path
        The cache file; created (with its folder) if missing.
    timeout_s : float
        How long (s) a connection waits for another process's write lock before failing.

    Attributes
    ----------
    moved_aside : Path or None
        Where an unusable file found at ``path`` was moved when this object opened it.
    """

    def __init__(self, path: str | os.PathLike[str], *, timeout_s: float = 60.0) -> None:
        self.path = Path(path)
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise RouteCacheError(f"timeout_s must be a positive number, got {timeout_s!r}")
        self.timeout_s = float(timeout_s)
        self._hits = 0
        self._misses = 0
        self._writes = 0
        self.moved_aside: Path | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._open_lock():
            problem = self._problem()
            if problem is not None:
                self.moved_aside = self._move_aside(problem)
            self._create_schema()
            problem = self._problem()
        if problem is not None:
            raise RouteCacheError(f"route cache {self.path}: unusable after rebuilding: {problem}")

    def __repr__(self) -> str:
        return f"RouteCache({str(self.path)!r})"

    # --- connections ------------------------------------------------------------------------
    @contextlib.contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        try:
            conn = sqlite3.connect(self.path, timeout=self.timeout_s, isolation_level=None)
        except sqlite3.Error as exc:
            raise RouteCacheError(f"route cache {self.path}: cannot open: {exc}") from exc
        try:
            conn.execute(f"PRAGMA busy_timeout = {int(self.timeout_s * 1000)}")
            conn.execute("PRAGMA synchronous = NORMAL")
            yield conn
        except sqlite3.Error as exc:
            raise RouteCacheError(f"route cache {self.path}: {exc}") from exc
        finally:
            conn.close()

    @contextlib.contextmanager
    def _open_lock(self) -> Iterator[None]:
        """Serialise check-and-repair between processes opening the same file."""
        if fcntl is None:  # pragma: no cover - not POSIX
            yield
            return
        lock_path = self.path.with_name(self.path.name + ".lock")
        with open(lock_path, "a+b") as handle:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)

    # --- check and repair -------------------------------------------------------------------
    def _problem(self) -> str | None:
        """Why the file cannot be used as this cache, or None (a missing or empty file is fine)."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return None
        with open(self.path, "rb") as handle:
            if handle.read(len(_SQLITE_HEADER)) != _SQLITE_HEADER:
                return "not an SQLite database"
        try:
            conn = sqlite3.connect(self.path, timeout=self.timeout_s, isolation_level=None)
        except sqlite3.Error as exc:
            return f"cannot open: {exc}"
        try:
            rows = conn.execute("PRAGMA quick_check").fetchall()
            if [tuple(r) for r in rows] != [("ok",)]:
                return "quick_check failed: " + "; ".join(str(r[0]) for r in rows[:5])
            tables = {
                r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            if not tables:
                return None  # an empty database: the schema is created next
            if not {"meta", "routes"} <= tables:
                return f"not a route cache (tables {sorted(tables)})"
            row = conn.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()
            if row is None or row[0] != str(CACHE_SCHEMA_VERSION):
                found = None if row is None else row[0]
                return f"schema version {found}, expected {CACHE_SCHEMA_VERSION}"
            columns = tuple(r[1] for r in conn.execute("PRAGMA table_info(routes)"))
            if columns != _ROUTE_COLUMNS:
                return f"routes table has columns {columns}, expected {_ROUTE_COLUMNS}"
        except sqlite3.Error as exc:
            return f"unreadable: {exc}"
        finally:
            conn.close()
        return None

    def _move_aside(self, problem: str) -> Path:
        stamp = time.strftime("%Y%m%dT%H%M%S")
        target = self.path.with_name(f"{self.path.name}.corrupt-{stamp}-{os.getpid()}")
        os.replace(self.path, target)
        for suffix in ("-wal", "-shm", "-journal"):
            side = self.path.with_name(self.path.name + suffix)
            with contextlib.suppress(FileNotFoundError):
                if suffix == "-wal":
                    os.replace(side, target.with_name(target.name + suffix))
                else:
                    side.unlink()
        warnings.warn(
            f"route cache {self.path} is unusable ({problem}); moved it to {target.name} and "
            "started an empty cache",
            RouteCacheWarning,
            stacklevel=3,
        )
        return target

    def _create_schema(self) -> None:
        with self._connect() as conn:
            conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT)")
            conn.execute(
                "CREATE TABLE IF NOT EXISTS routes "
                "(key TEXT PRIMARY KEY, value TEXT NOT NULL, created_at REAL NOT NULL)"
            )
            conn.execute(
                "INSERT OR IGNORE INTO meta (name, value) VALUES ('schema_version', ?)",
                (str(CACHE_SCHEMA_VERSION),),
            )
            conn.execute("COMMIT")

    def integrity_check(self) -> list[str]:
        """Run ``PRAGMA integrity_check`` on the file; ``["ok"]`` when it is sound."""
        with self._connect() as conn:
            return [str(r[0]) for r in conn.execute("PRAGMA integrity_check").fetchall()]

    # --- reading and writing ----------------------------------------------------------------
    def _decode(self, key: str, text: str) -> dict[str, Any] | None:
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            warnings.warn(
                f"route cache {self.path}: value of {key[:12]}... is not JSON; planning it again",
                RouteCacheWarning,
                stacklevel=3,
            )
            return None
        return value if isinstance(value, dict) else None

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored value of ``key``, or None (counted as a hit or a miss)."""
        with self._connect() as conn:
            row = conn.execute("SELECT value FROM routes WHERE key = ?", (key,)).fetchone()
        value = None if row is None else self._decode(key, row[0])
        if value is None:
            self._misses += 1
        else:
            self._hits += 1
        return value

    def get_many(self, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
        """Stored values of the keys that are present (one connection, in chunks of 500)."""
        wanted = list(dict.fromkeys(keys))
        found: dict[str, dict[str, Any]] = {}
        with self._connect() as conn:
            for start in range(0, len(wanted), 500):
                chunk = wanted[start : start + 500]
                marks = ",".join("?" * len(chunk))
                query = f"SELECT key, value FROM routes WHERE key IN ({marks})"
                for key, text in conn.execute(query, chunk):
                    value = self._decode(key, text)
                    if value is not None:
                        found[key] = value
        self._hits += len(found)
        self._misses += len(wanted) - len(found)
        return found

    def put(self, key: str, value: Mapping[str, Any]) -> None:
        """Store ``value`` (a JSON object) under ``key``, replacing any older value."""
        self.put_many({key: value})

    def put_many(self, items: Mapping[str, Mapping[str, Any]]) -> None:
        """Store several values in one transaction."""
        rows = []
        now = time.time()
        for key, value in items.items():
            if not isinstance(value, Mapping):
                raise RouteCacheError(f"route value for {key[:12]}... must be a mapping")
            try:
                text = json.dumps(value, sort_keys=True)
            except (TypeError, ValueError) as exc:
                raise RouteCacheError(f"route value for {key[:12]}... is not JSON: {exc}") from exc
            rows.append((key, text, now))
        if not rows:
            return
        with self._connect() as conn:
            conn.execute("BEGIN IMMEDIATE")
            try:
                conn.executemany(
                    "INSERT OR REPLACE INTO routes (key, value, created_at) VALUES (?, ?, ?)", rows
                )
            except BaseException:
                conn.execute("ROLLBACK")
                raise
            conn.execute("COMMIT")
        self._writes += len(rows)

    def __contains__(self, key: object) -> bool:
        with self._connect() as conn:
            return conn.execute("SELECT 1 FROM routes WHERE key = ?", (key,)).fetchone() is not None

    def __len__(self) -> int:
        with self._connect() as conn:
            return int(conn.execute("SELECT COUNT(*) FROM routes").fetchone()[0])

    def keys(self) -> list[str]:
        """Every stored key, sorted."""
        with self._connect() as conn:
            return [r[0] for r in conn.execute("SELECT key FROM routes ORDER BY key")]

    def stats(self) -> CacheStats:
        """Look-up counts of this object and the number of stored routes."""
        return CacheStats(
            hits=self._hits, misses=self._misses, writes=self._writes, entries=len(self)
        )


# ------------------------------------------------------------------------------------ batch use


@dataclass(frozen=True)
class PlanManyResult:
    """The routes of one :func:`plan_many` call.

    Attributes
    ----------
    values : Mapping[str, dict]
        The value of every requested key (from the cache or freshly planned).
    hits : int
        Keys found in the cache.
    planned : tuple of str
        Keys that were planned (the misses), in the order they finished.
    plan_time_s : float
        Wall time (s) spent planning the misses.
    """

    values: Mapping[str, dict[str, Any]]
    hits: int
    planned: tuple[str, ...]
    plan_time_s: float


def plan_many(
    requests: Mapping[str, T],
    plan_fn: Callable[[T], Mapping[str, Any]],
    cache: RouteCache,
    progress: Callable[[int, int], None] | None = None,
    *,
    executor: Executor | None = None,
) -> PlanManyResult:
    """Look up every request in the cache and plan only the misses.

    Parameters
    ----------
    requests : Mapping[str, T]
        Route key (see :func:`route_key`) -> whatever ``plan_fn`` needs to plan that route.
    plan_fn : callable
        Plans one route and returns its value (a JSON object). It must be picklable when a
        process pool is given as ``executor``. An exception from it stops the batch (routes
        planned before it stay cached) and is raised unchanged.
    cache : RouteCache
        Where values are looked up and where each newly planned value is stored as it finishes.
    progress : callable, optional
        Called as ``progress(done, total)`` with the number of misses planned so far and the
        number of misses, once before planning starts and after each route.
    executor : concurrent.futures.Executor, optional
        Plans the misses in parallel; without one they are planned here, one after another.

    Returns
    -------
    PlanManyResult
    """
    found = cache.get_many(requests.keys())
    values: dict[str, dict[str, Any]] = dict(found)
    misses = [key for key in requests if key not in found]
    total = len(misses)
    planned: list[str] = []
    if progress is not None:
        progress(0, total)
    started = time.perf_counter()

    def store(key: str, value: Mapping[str, Any]) -> None:
        if not isinstance(value, Mapping):
            raise RouteCacheError(f"plan_fn returned a {type(value).__name__}, not a mapping")
        cache.put(key, value)
        values[key] = dict(value)
        planned.append(key)
        if progress is not None:
            progress(len(planned), total)

    if executor is None:
        for key in misses:
            store(key, plan_fn(requests[key]))
    else:
        futures: dict[Future[Mapping[str, Any]], str] = {
            executor.submit(plan_fn, requests[key]): key for key in misses
        }
        try:
            for future in as_completed(futures):
                store(futures[future], future.result())
        finally:
            for future in futures:
                future.cancel()
    return PlanManyResult(
        values={key: values[key] for key in requests},
        hits=len(found),
        planned=tuple(planned),
        plan_time_s=time.perf_counter() - started,
    )
