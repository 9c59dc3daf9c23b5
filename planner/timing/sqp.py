"""The SQP runs of the minimum-time problem and their start point (:mod:`planner.timing.min_time`).

:func:`first_solve` is the first SQP of a problem: :func:`met_headings` meets the headings by
Gauss-Newton steps in log-times, :func:`run_sqp` runs the SQP (:mod:`planner.timing.screened_sqp`)
from there with a crude trust region in log-times, restarts and an iteration budget, and
:func:`feasible_start` (the times also scaled uniformly to the sampled limits) is the start
where that run fails.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.errors import SearchLimitError
from planner.timing.min_time_model import LOG_TIME_UNIT, BuiltSolver
from planner.timing.screened_sqp import QP_FAILED
from planner.timing.stall_stop import FEASIBLE
from planner.timing.zone_caps import graded

if TYPE_CHECKING:
    from planner.timing.min_time import PlannerSettings

# Each SQP run keeps every log-time within ±bound of its start (a crude trust region); a run that
# fails is repeated from the same start with the next, smaller bound.
_STEP_BOUNDS = (2.5, 0.7, 0.25)
_FEASIBLE = 1e-9  # a scaled constraint value up to this counts as met by a start point
MET = FEASIBLE  # the scaled violation up to which an iterate meets the rows (stall_stop)
_RESTARTS = 6
# Relative change of the total time over a whole SQP run below which a feasible run that ran out
# of iterations counts as converged ("acceptable level", as IPOPT calls it).
STALL = 1e-4
STALLED = "Solved_To_Acceptable_Level"
#: The statuses where a run's QP has no solution: ``sqpmethod``'s where the rows are degenerate
#: (its first step is garbage), and the screened SQP's (:mod:`planner.timing.screened_sqp`).
_NO_QP_STEP = ("Non_Regular_Sensitivities", QP_FAILED)


#: A run from the guess that ends above this multiple of the guess's total time is checked
#: against the uniform slow-down (the guess is a few per cent short of the optimum, rarely 15 %).
GUESS_REACH = 1.15


def first_solve(
    built: BuiltSolver,
    par: NDArray[np.float64],
    guess: NDArray[np.float64],
    cfg: PlannerSettings,
    local_first: bool,
    deadline: float | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool, str, int] | str:
    """The first SQP of a problem: (times, rows, converged, status, iterations), or why the
    passing points have no timing.

    The guess with its headings met is a few per cent short of the optimum and breaks some
    sampled rows, which the SQP restores in fewer iterations than from the feasible start (the
    guess slowed until every sampled row holds, about a quarter long), and to the same optimum
    where both exist. Where the run from the guess fails, the SQP runs from the feasible start.
    Where it ends far above the guess, the feasible start is looked for too: without one (no
    uniform slow-down holds, a bend that asks for walking pace), the points have no timing, and
    the route pipeline goes on to other passing points, which may time a far faster route.
    """
    met, why = met_headings(built, par, guess, cfg)
    if why:
        return why
    first = run_sqp(built, par, met, cfg, deadline)
    first_ok = first[2] and violation(first[1], built) <= MET
    if first_ok and np.sum(first[0]) <= GUESS_REACH * np.sum(met):
        return first
    start, why = feasible_start(built, par, met, cfg, local_first=local_first, headings_met=True)
    if why:
        return why
    if first_ok:
        return first
    second = run_sqp(built, par, start, cfg, deadline)
    return (*second[:4], first[4] + second[4])


def run_sqp(
    built: BuiltSolver,
    par: NDArray[np.float64],
    t: NDArray[np.float64],
    cfg: PlannerSettings,
    deadline: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool, str, int]:
    """Run the SQP from ``t``: (times, constraint values, converged, status, iterations).

    The NLP variables are x = log(t / t_start). Each run bounds x by ±bound on top of the
    interval-time bounds; a converged run that ends on such a bound, or one that ran out of
    iterations at a feasible point, is continued from there (fresh BFGS); a failed run is repeated
    from ``t`` with a smaller bound. If no run converges, the best feasible iterate is returned
    (``t`` itself when none is feasible).
    """
    m = t.size
    iterations = 0
    start = t
    g0 = np.array(built.constraints(start, par)).ravel()
    result: tuple[NDArray[np.float64], NDArray[np.float64], bool, str] = (start, g0, False, "")
    best = result  # the lowest-time iterate that meets the sampled constraints
    # (the start itself only if it meets them: a start short of the optimum often does not)
    best_total = float(np.sum(start)) if violation(g0, built) <= MET else math.inf
    for bound in _STEP_BOUNDS:
        t = start
        for _ in range(_RESTARTS):
            check_deadline(deadline)
            if iterations >= cfg.iteration_budget:
                return (*best, iterations)  # the best feasible iterate so far
            scale = t
            lo = np.log(cfg.min_interval_time_s / scale)
            hi = np.log(cfg.max_interval_time_s / scale)
            lbx, ubx = np.maximum(lo, -bound), np.minimum(hi, bound)
            sol = built.solve(
                x0=np.zeros(m),
                p=np.concatenate([par, scale]),
                lbx=lbx / LOG_TIME_UNIT,
                ubx=ubx / LOG_TIME_UNIT,
                lbg=built.lbg,
                ubg=built.ubg,
            )
            try:
                stats = built.stats()
            except RuntimeError:
                # CasADi cannot report the status of some failed QPs ("construction from null"):
                # that run failed.
                stats = {"success": False, "return_status": "solver_error"}
            iterations += int(stats.get("iter_count", 0))
            x = LOG_TIME_UNIT * np.array(sol["x"]).reshape(-1)
            success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
            t = np.exp(np.clip(np.nan_to_num(x), lbx, ubx)) * scale
            result = (t, np.array(sol["g"]).reshape(-1), success, str(stats.get("return_status")))
            feasible = violation(result[1], built) <= MET
            if feasible and np.sum(t) < best_total:
                best, best_total = (t, result[1], False, result[3]), float(np.sum(t))
            if not success:
                if feasible and built.stall.stopped:
                    # Stalled at a feasible point (:mod:`planner.timing.stall_stop`).
                    return (t, result[1], True, STALLED, iterations)
                if feasible and result[3] == "Search_Direction_Becomes_Too_Small":
                    # A feasible point the QP cannot improve: a vertex of the sampled rows
                    # (the usual optimum of a few intervals with many active limits).
                    return (t, result[1], True, STALLED, iterations)
                if feasible and result[3] == "Maximum_Iterations_Exceeded":
                    # A whole run that changed the total time by under STALL at a feasible point
                    # has converged for practical purposes (typically cycling between active
                    # sets); otherwise it is progressing slowly: restart with a fresh BFGS.
                    if abs(np.sum(scale) - np.sum(t)) <= STALL * np.sum(t):
                        return (t, result[1], True, STALLED, iterations)
                    continue
                if result[3] in _NO_QP_STEP and int(stats.get("iter_count", 0)) <= 1:
                    # The first QP at the start failed (degenerate or contradictory rows
                    # there): a smaller trust region asks the same QP in a smaller box. Over
                    # the shipped layouts no such run recovered with one (11 of 11 tried all
                    # three bounds in vain with sqpmethod; 12 of 12 on the paper site with
                    # the screened SQP).
                    return (*best, iterations)
                break
            on_bound = ((x <= lbx + 1e-6) & (lbx > lo)) | ((x >= ubx - 1e-6) & (ubx < hi))
            if not on_bound.any():
                return (*result, iterations)
        if result[2]:
            return (*result, iterations)
    return (*best, iterations)


def check_deadline(deadline: float | None) -> None:
    """Raise :class:`SearchLimitError` once ``time.perf_counter()`` is past ``deadline``.

    The wall-time safety net of a route: checked between SQP runs, refinements and pipeline
    stages, so a route that runs long stops within one solve of its limit. It never decides a
    route that finishes in time.
    """
    if deadline is not None and time.perf_counter() > deadline:
        raise SearchLimitError("the route's wall-time limit (route_settings.time_limit_s) ran out")


def feasible_start(
    built: BuiltSolver,
    par: NDArray[np.float64],
    t: NDArray[np.float64],
    cfg: PlannerSettings,
    local_first: bool = False,
    headings_met: bool = False,
) -> tuple[NDArray[np.float64], str]:
    """Interval times that meet every sampled constraint, near ``t``; or why there are none.

    First the headings: Gauss-Newton steps of minimum norm in log-times zero the heading errors
    (angles between the first/last acceleration and the start/arrival heading). Scaling all times
    by k keeps the path and so the headings, and slows everything down: then the smallest k (by
    doubling and bisection) that meets the sampled inequality constraints.

    With ``local_first`` (a guess slowed for speed zones, whose limits break at a few zone edges
    only), the intervals with failing rows are first slowed by the factors they need, graded
    over their neighbours (:func:`slowed_where_failing`), the headings met again and only then
    scaled (a start slowed where it fails, not everywhere); the uniform scaling of ``t`` where
    that finds none. With ``headings_met``, ``t`` already meets the headings
    (:func:`met_headings`).
    """
    met, why = (t, "") if headings_met else met_headings(built, par, t, cfg)
    if why:
        return met, why
    slowed = slowed_where_failing(built, par, met, cfg) if local_first else None
    if slowed is not None:
        met_again, why = met_headings(built, par, slowed, cfg)
        if not why:
            local = scaled_to_feasible(built, par, met_again, cfg)
            if not local[1]:
                return local
    return scaled_to_feasible(built, par, met, cfg)


def met_headings(
    built: BuiltSolver, par: NDArray[np.float64], t: NDArray[np.float64], cfg: PlannerSettings
) -> tuple[NDArray[np.float64], str]:
    """``t`` moved in log-times until the spline meets the start and arrival headings, or why
    it cannot (Gauss-Newton steps of minimum norm, backtracking)."""
    lo, hi = cfg.min_interval_time_s, cfg.max_interval_time_s
    z = np.log(np.clip(t, lo, hi))

    def heading_errors(z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        e, jac = built.headings(np.exp(z), par)
        return np.array(e).ravel(), np.array(jac) * np.exp(z)[None, :]

    err, jz = heading_errors(z)
    for _ in range(60):
        size = float(np.max(np.abs(err)))
        if size < 1e-10:
            break
        step = -np.linalg.lstsq(jz, err, rcond=None)[0]
        step *= min(1.0, 0.5 / max(float(np.max(np.abs(step))), 1e-300))
        for _ in range(30):  # backtrack until the error shrinks
            z_new = np.clip(z + step, math.log(lo), math.log(hi))
            err_new, jz_new = heading_errors(z_new)
            if float(np.max(np.abs(err_new))) < size:
                break
            step *= 0.5
        else:
            break
        z, err, jz = z_new, err_new, jz_new
    if np.max(np.abs(err)) > 1e-6:
        names = ("start", "goal")
        bad = int(np.argmax(np.abs(err)))
        return np.exp(z), (
            f"the {names[bad]} heading cannot be met by a spline through these passing points "
            f"(closest found: {abs(err[bad]):.3f} rad off); add or move passing points"
        )
    return np.exp(z), ""


def slowed_where_failing(
    built: BuiltSolver,
    par: NDArray[np.float64],
    t: NDArray[np.float64],
    cfg: PlannerSettings,
    ratio: float = 1.25,
    rounds: int = 4,
    max_factor: float = 1.5,
) -> NDArray[np.float64] | None:
    """``t`` slowed where sampled inequality rows fail, each interval by the factor its worst
    row asks for, graded by ``ratio`` per interval over its neighbours; None when nothing fails.

    A row over its limit by g (scaled: v²/v_max² − 1, F/F_max − 1, ...) asks for about
    √(1 + g) (speeds scale as 1/k, accelerations as 1/k²), at most ``max_factor`` per round,
    for ``rounds`` rounds (slowing a stretch changes the spline's speeds nearby). Grading keeps
    the spline on its positions (times that jump make it swing: the steering rows then fail,
    which no slowing mends). The creep rows are left to the uniform scaling that follows.
    """
    lo, hi = cfg.min_interval_time_s, cfg.max_interval_time_s
    rows = ~np.isfinite(built.lbg) & ~_creep_rows(built)
    at = _row_owners(built)
    out = np.asarray(t, dtype=float).copy()
    changed = False
    for _ in range(rounds):
        g = np.array(built.constraints(out, par)).ravel()
        bad = rows & (g > _FEASIBLE)
        if not bad.any():
            break
        need = np.ones(out.size)
        np.maximum.at(need, at[bad], np.sqrt(1.0 + np.minimum(g[bad], max_factor**2 - 1.0)))
        out = np.clip(out * graded(need, ratio), lo, hi)
        changed = True
    return out if changed else None


def scaled_to_feasible(
    built: BuiltSolver, par: NDArray[np.float64], t: NDArray[np.float64], cfg: PlannerSettings
) -> tuple[NDArray[np.float64], str]:
    """``t`` times the smallest factor (to 1.6 %) that meets the sampled inequality constraints.

    Scaling all times keeps the path and the headings and slows everything down: every limit
    but the creep rows (a minimum speed, which slowing breaks) is met from some factor on, so the
    factor is searched on those, and the creep rows are checked at the factor found. Where they
    fail there (one bend needs walking pace, and the start-up then crawls), the times are mended
    locally (:func:`_slowed_locally`), first from that scaling (sped up only where they crawl),
    then from ``t``.
    """
    lo, hi = cfg.min_interval_time_s, cfg.max_interval_time_s
    creep = _creep_rows(built)
    inequality = ~np.isfinite(built.lbg) & ~creep

    def worst(k: float) -> float:
        g = np.array(built.constraints(k * t, par)).ravel()
        return float(np.max(g[inequality]))

    k_lo, k_hi = 0.0, 1.0
    while worst(k_hi) > _FEASIBLE:
        k_lo, k_hi = k_hi, 2.0 * k_hi
        if k_hi * float(np.max(t)) > hi:
            local = _slowed_locally(built, par, t, cfg, inequality | creep)
            if local is not None:
                return local, ""
            return k_hi * t, "no interval times within max_interval_time_s meet the constraints"
    if k_lo == 0.0:  # already feasible: shrink while it stays feasible
        k_lo = 0.5
        while worst(k_lo) <= _FEASIBLE and k_lo * float(np.min(t)) > lo:
            k_hi, k_lo = k_lo, 0.5 * k_lo
    for _ in range(6):  # within 1.6 % of the tightest uniform scaling
        mid = 0.5 * (k_lo + k_hi)
        if worst(mid) <= _FEASIBLE:
            k_hi = mid
        else:
            k_lo = mid
    g = np.array(built.constraints(k_hi * t, par)).ravel()
    if creep.any() and float(np.max(g[creep])) > _FEASIBLE:
        local = _slowed_locally(built, par, k_hi * t, cfg, inequality | creep)
        if local is None:
            local = _slowed_locally(built, par, t, cfg, inequality | creep)
        if local is not None:
            return local, ""
        return k_hi * t, (
            "slowed down until every limit holds, the route crawls below the creep speed "
            "between its start-up and its stop"
        )
    return np.clip(k_hi * t, lo, hi), ""


def _slowed_locally(
    built: BuiltSolver,
    par: NDArray[np.float64],
    t: NDArray[np.float64],
    cfg: PlannerSettings,
    rows: NDArray[np.bool_],
    factor: float = 1.25,
    rounds: int = 40,
) -> NDArray[np.float64] | None:
    """Times that meet the sampled ``rows``, slowed only where they fail, or None.

    Where no uniform scaling works (a tight bend that needs walking pace, where the rest of the
    route then crawls), the intervals with a failing row and their neighbours are slowed by
    ``factor`` round by round (slowing a stretch changes the spline there only). Interval
    times stay within the settings' bounds; the creep rows are among ``rows``, so a route
    that crawls is not returned.
    """
    lo, hi = cfg.min_interval_time_s, cfg.max_interval_time_s
    m = t.size
    t = t.copy()
    creep = _creep_rows(built)
    at = _row_owners(built)
    for _ in range(rounds):
        g = np.array(built.constraints(t, par)).ravel()
        bad = rows & (g > _FEASIBLE)
        if not bad.any():
            return np.asarray(np.clip(t, lo, hi), dtype=float)
        grow = np.zeros(m, dtype=bool)
        for j in np.unique(at[bad & ~creep]):
            grow[max(0, j - 1) : j + 2] = True
        # a creep row fails where the route has become too slow: that interval is sped up
        shrink = np.zeros(m, dtype=bool)
        shrink[np.unique(at[bad & creep])] = True
        shrink &= ~grow
        t = np.where(grow, t * factor, np.where(shrink, t / factor, t))
        if np.any(t > hi) or np.any(t < lo):
            return None
    return None


def _creep_rows(built: BuiltSolver) -> NDArray[np.bool_]:
    """Which rows are creep rows (a minimum speed: slowing breaks them, speeding up mends)."""
    return np.array([kind == "creep" for kind in built.row_kinds], dtype=bool)


def _row_owners(built: BuiltSolver) -> NDArray[np.int_]:
    """The interval each row is mended in: its own; the rows of no interval (rest points,
    headings) count for the first interval, the goal's too."""
    return np.where(built.row_interval >= 0, built.row_interval, 0)


def violation(g: NDArray[np.float64], built: BuiltSolver) -> float:
    """Largest violation of the scaled constraints lbg ≤ g ≤ ubg."""
    if not np.all(np.isfinite(g)):
        return math.inf
    over = np.maximum(g - built.ubg, 0.0)
    under = np.where(np.isfinite(built.lbg), np.maximum(built.lbg - g, 0.0), 0.0)
    return float(np.max(np.maximum(over, under), initial=0.0))


def worst_rows(g: NDArray[np.float64], built: BuiltSolver, n: int = 3) -> list[str]:
    """Kinds of the most violated constraint rows, worst first, without repeats."""
    viol = np.maximum(g - built.ubg, 0.0)
    viol = np.maximum(viol, np.where(np.isfinite(built.lbg), built.lbg - g, 0.0))
    names: list[str] = []
    for i in np.argsort(-viol):
        if viol[i] <= 1e-5 or len(names) >= n:
            break
        j = int(built.row_interval[i])
        label = built.row_kinds[i] + (f" (interval {j + 1})" if j >= 0 else "")
        if label not in names:
            names.append(label)
    return names
