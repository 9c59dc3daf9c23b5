"""CasADi expressions of the minimum-time problem: interval times → sampled, scaled constraints.

The decision variables are the m interval times t_j, as x_j = log(t_j / s_j) relative to the
starting times s_j (accelerations go like 1/t², which is far closer to linear in log t). Passing
points, the vehicle's parameters, headings, the creep speed and the sample positions enter as a
parameter vector, so one built solver serves every problem with the same number of intervals,
samples per interval and goal-heading flag (:func:`build_solver` is cached on exactly that key).

The clamped cubic spline is solved symbolically (Thomas algorithm on the knot velocities), so the
constraints and their exact derivatives are functions of the times alone. The rows of an
interval's k samples are one small function of its six spline coefficients and the ends of its
sampled stretch, built once per k and mapped over the intervals (so a solver of a new size costs
little to build), and the Jacobian is assembled by the chain rule: that function's 8-wide
derivative block per interval times the spline's dense ∂(coefficients, stretch)/∂t. Constraints,
all g ≤ 0 or g = 0 and scaled by their limits (docs/model.md's model and signs):

* start heading, direction form: (d_x sin θ_i − d_y cos θ_i)/|d| = 0 and (d_x cos θ_i + d_y
  sin θ_i)/|d| ≥ ½ (with the equality: the first acceleration points along θ_i); the same at the
  goal for the last acceleration against the arrival heading, when one is given;
* at every sample: speed V²/v_lim² ≤ 1; drive force (m A_x + μ_r m g)/F_max ≤ 1 and drive power
  (m A_x + μ_r m g)·V/P ≤ 1 (the kink of F_max(V) = min(F, P/V) as two smooth constraints; for
  A_x ≤ 0 both are slack); friction circles (F_x² + F_y² − μ² F_z²)/(μ m g)² ≤ 0 per axle;
  steering δ²/δ_max² ≤ 1.

**Sampling.** Every interval at k normalised positions of its sampled stretch (the interval, or
its part above creep speed in the first and last), interval ends included; the jerk-dependent rows
(drive force and power, friction circles and steering: ω̇ and the sideslip jump at a knot) also at
the left end of every interior knot.

**Creep speed.** Steering and lateral tire forces are exempt only during the start-up and the
stop, below the creep speed (docs/model.md). In the first interval the sampled stretch starts at the
(symbolic, Newton-refined) time τ_c where V first reaches the creep speed, and in the last it ends
where V falls to it again; the crossing, where the start-up steering demand peaks (δ ~ L ω/V with
ω finite at the start), is always a sample. Below creep only the longitudinal rows are sampled,
with β = 0 and ψ = θ as in :mod:`planner.vehicle.dynamics`; at V = 0 the direction of motion is
that of the acceleration (its opposite at the stop). Between the crossings every sample carries
all the lateral rows and a row V ≥ creep: a route never crawls mid-route, and no limit is relaxed
at low speed there.

**Branches.** The braking/accelerating split of F_x (docs/model.md) is discontinuous at A_x = 0 by
the
rolling resistance; it is blended smoothly over |A_x| ≤ 2 ε on the conservative side (the larger
force near A_x = 0 on each axle), so the sampled constraints are C² and never looser than the
dense check.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.timing.chain_jacobian import ChainLayout
from planner.timing.compiled import compiled
from planner.timing.nlp_blocks import (
    N_CHAIN,
    N_COEF,
    REST_KINDS,
    chained,
    interval_function,
    rest_function,
    sample_function,
    spline_functions,
)
from planner.timing.nlp_rows import (
    CREEP_KINDS,
    EPS_H,
    JERK_KINDS,
    LATERAL_KINDS,
    N_VEHICLE,
    SPEED_LIMIT_INDEX,
)
from planner.timing.screened_sqp import ScreenedSQP
from planner.timing.stall_stop import StallStop

_QP_OPTIONS: dict[str, dict[str, Any]] = {
    "qrqp": {"print_iter": False, "print_header": False, "error_on_fail": False},
    "daqp": {"error_on_fail": False},
}

#: The NLP variable is log(t / t_start) in units of this. BFGS starts from the identity, so the
#: unit sets the length of the first steps: a step in log-time is about the unit squared times
#: the objective's gradient there (each interval's share of the total). With 1, a start 15 %
#: slow (the zones' guess) took 15-25 iterations of a few per cent each; with 2.5 the zoned
#: runs take half the iterations to the same routes, the others about as many.
LOG_TIME_UNIT = 2.5
#: BFGS's first curvature of a moved position's offset (per m², against 1 for a scaled log
#: time): the identity kept the offsets' first steps short, and the moving solve spent its
#: iterations getting there. Measured on the paper site's 20 routes, empty: 5 iterations from
#: 0.03 save what 10 from the identity did (270.48 against 270.64 s, without moving 284.84 s),
#: at three quarters of the compute; 0.01-0.1 alike, 10 and 100 save less.
OFFSET_CURVATURE = 0.03


@dataclass(frozen=True)
class SolverSpec:
    """Hashable options of the SQP (part of the cache key of :func:`build_solver`)."""

    max_iter: int = 100
    tol_pr: float = 1e-7
    tol_du: float = 1e-7
    hessian: str = "limited-memory"
    qpsol: str = "daqp"
    max_iter_ls: int = 10
    min_step_size: float = 1e-10
    #: Run :class:`planner.timing.screened_sqp.ScreenedSQP` (QPs of the rows near their
    #: limits) instead of ``sqpmethod`` where the Hessian is BFGS's; ``sqpmethod`` for
    #: comparison and for the exact Hessian.
    screened: bool = True


@dataclass(frozen=True, eq=False)
class BuiltSolver:
    """A built NLP solver and the helpers to read its constraint rows.

    Attributes
    ----------
    solver : casadi.Function
        ``nlpsol`` over x = log(t / scale) / LOG_TIME_UNIT (m relative log times); its parameter
        vector is the problem's (length ``n_params``) followed by the m scales (s). Run it
        through :meth:`solve`, which starts its stall stop afresh.
    crossings : casadi.Function
        (t, p) → [τ_c, σ_e]: creep-speed crossing after the start (time into interval 1) and
        before the stop (time before the end of interval m).
    constraints : casadi.Function
        (t, p) → g, every constraint row.
    headings : casadi.Function
        (t, p) → (e, ∂e/∂t): heading errors (rad; start, then goal if given) as signed angles
        between the first acceleration and the start heading (the reversed last acceleration and
        the arrival heading), and their Jacobian.
    row_kinds : tuple of str
        Constraint kind of every row of g.
    row_interval : ndarray of int, shape (n_g,)
        Interval of every row (−1 for the heading rows).
    n_params : int
    stall : StallStop
        The solver's ``iteration_callback`` (:mod:`planner.timing.stall_stop`).
    screened : ScreenedSQP or None
        The SQP that :meth:`solve` runs instead of ``solver`` (its QPs hold the rows near their
        limits, :mod:`planner.timing.screened_sqp`); None: ``solver`` itself.
    """

    solver: Any
    crossings: Any
    constraints: Any
    headings: Any
    row_kinds: tuple[str, ...]
    row_interval: NDArray[np.int_]
    n_params: int
    lbg: NDArray[np.float64]
    ubg: NDArray[np.float64]
    stall: StallStop
    screened: ScreenedSQP | None = None

    def solve(self, **args: Any) -> Any:
        """One run of the solver (``args`` as ``solver``'s), its stall stop started afresh: the
        stop's window holds this run's iterates only, so no run depends on the one before."""
        self.stall.reset()
        if self.screened is not None:
            return self.screened(**{k: np.asarray(v, dtype=float).ravel() for k, v in args.items()})
        return self.solver(**args)

    def stats(self) -> dict[str, Any]:
        """The last run's statistics (``iter_count``, ``success``, ``return_status``)."""
        if self.screened is not None:
            return self.screened.stats()
        return dict(self.solver.stats())


@dataclass(frozen=True, eq=False)
class SmallRows:
    """The small rows as an SX function of (first interval's chain quantities (8), last
    interval's (8), last time, start direction (2), [goal direction (2)], vehicle) → (rows,
    ∂rows/∂(first, last, last time)), and each row's (kind, equality)."""

    function: Any
    labels: tuple[tuple[str, bool], ...]


@cache
def _small_rows_function(has_goal: bool) -> SmallRows:
    """The heading, rest-point and creep-stretch rows (:func:`build_solver`) from the first and
    last intervals: coefficients (b, d, e of x and y), lo, hi of each, and the last time."""
    q_first = ca.SX.sym("q_first", N_CHAIN)
    q_last = ca.SX.sym("q_last", N_CHAIN)
    t_last = ca.SX.sym("t_last")
    u_start = ca.SX.sym("u_start", 2).T
    u_goal = ca.SX.sym("u_goal", 2).T if has_goal else None
    veh = ca.SX.sym("veh", N_VEHICLE + 1)
    c_first, c_last = q_first[0:N_COEF], q_last[0:N_COEF]
    tau_c = q_first[N_COEF]  # lo of the first interval: the creep crossing after the start
    sig_e = t_last - q_last[N_COEF + 1]  # the last time less hi of the last interval
    d_first = c_first[2:4].T
    d_last, e_last = c_last[2:4].T, c_last[4:6].T
    rows: list[Any] = []
    labels: list[tuple[str, bool]] = []
    # Headings.
    nd0 = ca.sqrt(ca.sumsqr(d_first) + EPS_H**2)
    rows.append((d_first[0] * u_start[1] - d_first[1] * u_start[0]) / nd0)
    labels.append(("start_heading", True))
    rows.append(0.5 - (d_first[0] * u_start[0] + d_first[1] * u_start[1]) / nd0)
    labels.append(("start_heading", False))
    acc_end = 2.0 * d_last + 6.0 * e_last * t_last
    if u_goal is not None:
        ne = ca.sqrt(ca.sumsqr(acc_end) + EPS_H**2)
        rows.append((acc_end[0] * u_goal[1] - acc_end[1] * u_goal[0]) / ne)
        labels.append(("goal_heading", True))
        rows.append(0.5 + (acc_end[0] * u_goal[0] + acc_end[1] * u_goal[1]) / ne)
        labels.append(("goal_heading", False))
    # Below creep: the rest points (direction from the acceleration) and the middle of the
    # start-up and stopping stretches.
    rest_acc = ca.horzcat(2.0 * d_first.T, acc_end.T)
    rest_dir = ca.horzcat(u_start.T, (-acc_end if u_goal is None else u_goal).T)
    rows.append(ca.vec(rest_function().map(2)(rest_acc, rest_dir, veh)))
    labels.extend([(kind, False) for kind in REST_KINDS] * 2)
    creep_coef = ca.horzcat(c_first, c_last)
    creep_tau = ca.horzcat(0.5 * tau_c, t_last - 0.5 * sig_e)
    rows.append(ca.vec(sample_function().map(2)(creep_coef, creep_tau, veh)))
    labels.extend([(kind, False) for kind in CREEP_KINDS] * 2)
    g = ca.vertcat(*rows)
    inputs = [q_first, q_last, t_last, u_start.T] + ([u_goal.T] if u_goal is not None else [])
    fn = ca.Function(
        "small_rows",
        [*inputs, veh],
        [g, ca.jacobian(g, ca.vertcat(q_first, q_last, t_last))],
    )
    return SmallRows(fn, tuple(labels))


def parameter_vector(
    points: NDArray[np.float64],
    vehicle_vec: NDArray[np.float64],
    start_heading: float,
    goal_heading: float | None,
    creep_speed_mps: float,
    samples: NDArray[np.float64],
    time_scale_s: float,
    speed_caps: NDArray[np.float64] | None = None,
    normals: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Pack the NLP parameters (see :func:`build_solver` for the layout).

    ``speed_caps`` (m, k) is the speed limit of every sample (m/s, speed zones); default the
    vehicle vector's speed limit everywhere. ``normals`` (m - 1, 2): the unit directions the
    interior points move along, for a solver built with ``move``.
    """
    goal = [] if goal_heading is None else [math.cos(goal_heading), math.sin(goal_heading)]
    if speed_caps is None:
        speed_caps = np.full(samples.shape, vehicle_vec[SPEED_LIMIT_INDEX])
    return np.concatenate(
        [
            points.ravel(),
            vehicle_vec,
            [math.cos(start_heading), math.sin(start_heading)],
            goal,
            [creep_speed_mps, 1.0 / time_scale_s],
            samples.ravel(),
            np.asarray(speed_caps, dtype=float).reshape(samples.shape).ravel(),
            np.zeros(0) if normals is None else np.asarray(normals, dtype=float).ravel(),
        ]
    )


#: Total m·k of the solvers :func:`build_solver` keeps: a built solver takes about 21 kB per
#: constraint sample (m = 40, k = 12: 10 MB; its dense Jacobian buffers dominate), so this bounds
#: the cache near 1.5 GB per process.
SOLVER_CACHE_BUDGET = 70000
_SOLVERS: OrderedDict[tuple[int, int, bool, SolverSpec, bool], BuiltSolver] = OrderedDict()


def build_solver(
    m: int, k: int, has_goal: bool, spec: SolverSpec, move: bool = False
) -> BuiltSolver:
    """Build (once per key, least recently used first out) the SQP over m times, k samples each.

    With ``move`` the m − 1 interior passing points are variables too (offsets from the points
    of the parameter vector along their normals, m). See :func:`_build` for the formulation and
    the parameter layout. The cache is bounded by :data:`SOLVER_CACHE_BUDGET` (sum of m·k), not
    by a count: solvers grow with their size.
    """
    key = (m, k, has_goal, spec, move)
    if key in _SOLVERS:
        _SOLVERS.move_to_end(key)
        return _SOLVERS[key]
    built = _build(m, k, has_goal, spec, move)
    _SOLVERS[key] = built
    while len(_SOLVERS) > 1 and sum(a * b for a, b, *_ in _SOLVERS) > SOLVER_CACHE_BUDGET:
        _SOLVERS.popitem(last=False)
    return built


def _build(m: int, k: int, has_goal: bool, spec: SolverSpec, move: bool = False) -> BuiltSolver:
    """Build the SQP over m interval times with k samples per interval.

    With ``move``, the NLP variables are followed by the offsets (m) of the m − 1 interior
    points from those of the parameter vector, each along its unit normal; the helper functions
    are those of the unmoved points.

    Parameter vector layout: points (m+1, 2) row-major; the vehicle vector (N_VEHICLE); cos, sin of
    the start heading; cos, sin of the goal heading (only if ``has_goal``); creep speed (m/s);
    1/time scale (1/s, objective scaling); sample positions (m, k) in [0, 1] row-major, each
    interval's positions spanning its sampled stretch (above creep in the first and last); the
    speed limit of every sample (m, k) row-major (m/s: the vehicle's, or a speed zone's); with
    ``move``, the unit normals (m − 1, 2) row-major of the interior points.

    The problem is an MX graph of the symbolic spline (O(m)) and per-interval row functions
    mapped over the intervals; the Jacobian of every row is assembled by the chain rule (the
    few rows at the ends through the first and last intervals' chains).
    """
    t = ca.MX.sym("t", m)
    n_p = 2 * (m + 1) + N_VEHICLE + 2 + (2 if has_goal else 0) + 2 + 2 * m * k
    n_p += 2 * (m - 1) if move else 0
    p = ca.MX.sym("p", n_p)
    pos = 0
    pts = ca.reshape(p[pos : pos + 2 * (m + 1)], 2, m + 1).T
    pos += 2 * (m + 1)
    veh_at = pos
    pos += N_VEHICLE
    u_start = p[pos : pos + 2].T
    pos += 2
    u_goal = None
    if has_goal:
        u_goal = p[pos : pos + 2].T
        pos += 2
    creep = p[pos]
    veh = ca.vertcat(p[veh_at : veh_at + N_VEHICLE], creep)
    inv_scale_index = pos + 1
    pos += 2
    sam = ca.reshape(p[pos : pos + m * k], k, m)  # (k, m): column j holds interval j's positions
    pos += m * k
    caps = ca.reshape(p[pos : pos + m * k], k, m)  # (k, m): the samples' speed limits
    pos += m * k

    # With ``move``: each interior point moves along its unit normal (the last 2(m - 1)
    # parameters): one variable a point, not two (the QP's cost grows with their square, and
    # a move along the path barely changes the spline's shape).
    n_off = m - 1 if move else 0
    off = ca.MX.sym("off", n_off)
    if move:
        normals = ca.reshape(p[pos : pos + 2 * n_off], 2, n_off).T
        moved = ca.horzcat(off * normals[:, 0], off * normals[:, 1])
        pts = pts + ca.vertcat(ca.MX.zeros(1, 2), moved, ca.MX.zeros(1, 2))
    n_z = m + n_off  # the constraint Jacobian is taken in z = (t, off)
    values, chain_fn = spline_functions(m, move)
    coef, stretch, cross = values(t, pts, creep)
    tau_c, sig_e = cross[0], cross[1]
    d_first = coef[2:4, 0].T
    d_last, e_last = coef[2:4, m - 1].T, coef[4:6, m - 1].T
    kinds: list[str] = []
    where: list[int] = []
    lbg: list[float] = []

    def label(sample_kinds: list[str], intervals: list[int], equality: bool = False) -> None:
        kinds.extend(sample_kinds)
        where.extend(intervals)
        lbg.extend([0.0 if equality else -math.inf] * len(sample_kinds))

    # The small rows (headings, rest points, creep stretches) depend on the times and points
    # only through the first and last intervals' chain quantities (coefficients, lo, hi) and
    # the last time: their Jacobian is their own 17 columns times those chains, as for the
    # sampled rows (CasADi's differentiation of them through the spline took 0.47 of a 0.83 ms
    # evaluation at 40 intervals).
    small_fn = _small_rows_function(u_goal is not None)
    for kind, equality in small_fn.labels:
        label([kind], [-1], equality)
    q_first = ca.vertcat(coef[:, 0], stretch[:, 0])
    q_last = ca.vertcat(coef[:, m - 1], stretch[:, m - 1])
    u_args = [u_start.T] + ([u_goal.T] if u_goal is not None else [])
    g_small, d_small = small_fn.function(q_first, q_last, t[m - 1], *u_args, veh)

    # Heading errors as angles (rad, zero only in the forward direction): for the initial guess.
    d0 = d_first
    acc_end = 2.0 * d_last + 6.0 * e_last * t[m - 1]
    errors = [ca.atan2(d0[0] * u_start[1] - d0[1] * u_start[0], ca.dot(d0, u_start))]
    if u_goal is not None:
        errors.append(
            ca.atan2(acc_end[1] * u_goal[0] - acc_end[0] * u_goal[1], -ca.dot(acc_end, u_goal))
        )
    heading_err = ca.vertcat(*errors)

    # Every interval above creep, kind by kind over its k samples; then the left limits at the
    # interior knots: the jerk (so ω̇, β, δ and the lateral forces) jumps at a knot, and the
    # sample at a knot above is the right limit (the start of the next interval).
    # The Jacobian comes out in the NLP's variables: each column c of z scaled by w_c (the
    # chain rule's d z_c / d x_c), applied to the chain's 8 rows per interval rather than to
    # the assembled rows (a tenth of the products).
    w = ca.MX.sym("w", n_z)
    chain = chain_fn(t, pts, creep)  # (8, m·n_z); with move, in the points' x and y
    if move:  # in the normal offsets: d/d off_j = n_jx d/dx_j + n_jy d/dy_j
        along = ca.MX(
            ca.Sparsity.triplet(
                2 * n_off, n_off, list(range(2 * n_off)), [j for j in range(n_off) for _ in (0, 1)]
            ),
            ca.vec(normals.T),
        )
        to_off = ca.diagcat(ca.MX.eye(m), along)
        blocks = ca.horzsplit(chain, m + 2 * n_off)  # per interval: the times, then x, y
        chain = ca.horzcat(*[ca.mtimes(b, to_off) for b in blocks])
    chain = chain * ca.repmat(w.T, N_CHAIN, m)
    lo, hi = stretch[0, :], stretch[1, :]
    n_rows = len(LATERAL_KINDS)
    # The row functions as machine code where a compiler is at hand (the same values): then the
    # graph stays MX around them (an external function cannot be expanded to SX).
    rows_fn, knot_fn = interval_function(k), interval_function(1)
    machine = compiled(rows_fn), compiled(knot_fn)
    expand = machine[0] is None or machine[1] is None
    if not expand:
        rows_fn, knot_fn = machine
    interval_rows, interval_jac = rows_fn.map(m)(coef, lo, hi, sam, caps, veh)
    g_parts = [g_small, ca.vec(interval_rows)]
    # d small / d z: through the first and last intervals' chains (already in x's scale) and,
    # explicitly, the last time (column m - 1 of z, scaled by its w)
    last_time = ca.MX(1, n_z)
    last_time[0, m - 1] = w[m - 1]
    small_jac = (
        ca.mtimes(d_small[:, 0:N_CHAIN], chain[:, 0:n_z])
        + ca.mtimes(d_small[:, N_CHAIN : 2 * N_CHAIN], chain[:, (m - 1) * n_z : m * n_z])
        + ca.mtimes(d_small[:, 2 * N_CHAIN], last_time)
    )
    jac_parts = [
        small_jac,
        chained(interval_jac, chain, n_rows * k, n_z, m),
    ]
    for j in range(m):
        label([kind for kind in LATERAL_KINDS for _ in range(k)], [j] * n_rows * k)
    if m > 1:
        jerk_rows = [LATERAL_KINDS.index(kind) for kind in JERK_KINDS]
        ones = ca.DM.ones(1, m - 1)
        knot_rows, knot_jac = knot_fn.map(m - 1)(
            coef[:, 0 : m - 1], lo[0 : m - 1], hi[0 : m - 1], ones, caps[k - 1, 0 : m - 1], veh
        )
        g_parts.append(ca.vec(knot_rows[jerk_rows, :]))
        knot_chain = chain[:, 0 : n_z * (m - 1)]
        jac_parts.append(chained(knot_jac[jerk_rows, :], knot_chain, len(jerk_rows), n_z, m - 1))
        for j in range(m - 1):
            label(list(JERK_KINDS), [j] * len(JERK_KINDS))

    g_rows = ca.vertcat(*g_parts)
    g_jac = ca.vertcat(*jac_parts)
    # The Jacobian's factors, for the screened SQP (planner.timing.chain_jacobian): the small
    # rows' dense block, the rows' 8-wide blocks per interval and knot, and the chains.
    knot_blocks = knot_jac[jerk_rows, :] if m > 1 else ca.MX(len(JERK_KINDS), 0)
    factors = [ca.densify(jac_parts[0]), ca.densify(interval_jac), ca.densify(knot_blocks)]
    factors.append(ca.densify(chain))
    constraints = ca.Function("constraints", [t, off, p], [g_rows])
    constraint_jacobian = ca.Function("constraint_jacobian", [t, off, p, w], [g_rows, g_jac])
    jacobian_factors = ca.Function("jacobian_factors", [t, off, p, w], [g_rows, *factors])

    # The NLP works in log-times relative to a per-interval scale (the starting times):
    # t = scale · exp(x). Accelerations go like 1/t², so they are far closer to linear in x.
    # Offsets of moved points stay in metres.
    x = ca.MX.sym("x", m + n_off)
    p_all = ca.MX.sym("p", n_p + m)
    t_x = p_all[n_p:] * ca.exp(LOG_TIME_UNIT * x[:m])
    off_x = x[m:]
    f_x = ca.sum1(t_x) * p_all[inv_scale_index]
    w_x = ca.vertcat(LOG_TIME_UNIT * t_x, ca.MX.ones(n_off))
    g_x, jac_x = constraint_jacobian(t_x, off_x, p_all[:n_p], w_x)
    grad_f = ca.vertcat(LOG_TIME_UNIT * t_x * p_all[inv_scale_index], ca.MX.zeros(n_off))
    jac_fg = ca.Function(
        "nlp_jac_fg",
        [x, p_all],
        [f_x, grad_f, g_x, jac_x],
        ["x", "p"],
        ["f", "grad_f_x", "g", "jac_g_x"],
    )
    factor_fg = ca.Function(
        "nlp_jac_factors",
        [x, p_all],
        [f_x, grad_f, *jacobian_factors(t_x, off_x, p_all[:n_p], w_x)],
    )
    nlp = {"x": x, "p": p_all, "f": f_x, "g": constraints(t_x, off_x, p_all[:n_p])}
    stall = StallStop("stall_stop", m + n_off, np.array(lbg), np.zeros(len(lbg)), n_p + m)
    opts: dict[str, Any] = {
        "qpsol": spec.qpsol,
        "qpsol_options": _QP_OPTIONS[spec.qpsol],
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "max_iter": spec.max_iter,
        "tol_pr": spec.tol_pr,
        "tol_du": spec.tol_du,
        "hessian_approximation": spec.hessian,
        "max_iter_ls": spec.max_iter_ls,
        "min_step_size": spec.min_step_size,
        "error_on_fail": False,
        "show_eval_warnings": False,
        "jac_fg": jac_fg,
        # Without compiled row functions, expanded to SX once built: as cheap to build from
        # the mapped graph, and solves run 2-3x faster than in the MX virtual machine (15x
        # with the exact Hessian), measured. With them, an SQP iteration costs about 70 % of
        # the expanded one's and a build half.
        "expand": expand,
        # No multipliers of the bounds or the parameters after a solve: nothing uses them, and
        # their function (the Lagrangian's gradient by reverse differentiation) is the one
        # thing that would differentiate compiled row functions (by finite differences): so it
        # is never called (counted: 0 calls of nlp_grad).
        "calc_lam_p": False,
        "calc_lam_x": False,
        "iteration_callback": stall,
    }
    if spec.hessian == "exact":
        opts["convexify_strategy"] = "eigen-clip"
    solver = ca.nlpsol("min_time", "sqpmethod", nlp, opts)
    unmoved = ca.MX.zeros(n_off)
    crossings = ca.Function("crossings", [t, off, p], [ca.vertcat(tau_c, sig_e)])
    crossings = ca.Function("crossings", [t, p], [crossings(t, unmoved, p)])
    headings = ca.Function("headings", [t, off, p], [heading_err, ca.jacobian(heading_err, t)])
    headings = ca.Function("headings", [t, p], list(headings(t, unmoved, p)))
    # The rows outside the solver (the start point's scaling evaluates them a dozen times) come
    # from the solver's own SX copy at x = 0 (t = scale · e⁰ = t exactly): 20x faster than the
    # MX graph (0.3 ms instead of 6 ms at 24 intervals, 12 samples), and no second expansion.
    fg = solver.get_function("nlp_fg")
    rows = fg(ca.MX.zeros(m + n_off), ca.vertcat(p, t))[1]
    return BuiltSolver(
        solver=solver,
        crossings=crossings,
        constraints=ca.Function("constraints", [t, p], [rows]),
        headings=headings,
        row_kinds=tuple(kinds),
        row_interval=np.array(where, dtype=int),
        n_params=n_p,
        lbg=np.array(lbg),
        ubg=np.zeros(len(lbg)),
        stall=stall,
        screened=ScreenedSQP(
            solver.get_function("nlp_fg"),
            factor_fg,
            spec.max_iter,
            spec.tol_pr,
            spec.tol_du,
            spec.max_iter_ls,
            spec.min_step_size,
            stall,
            layout=ChainLayout(g_small.numel(), n_rows * k, len(JERK_KINDS), m, n_z),
            initial_hessian=np.concatenate([np.ones(m), np.full(n_off, OFFSET_CURVATURE)]),
        )
        if spec.screened and spec.hessian == "limited-memory"
        else None,
    )
