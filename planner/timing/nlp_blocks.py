"""The symbolic building blocks of the minimum-time NLP's solvers
(:func:`planner.timing.min_time_model.build_solver`): the spline of m intervals and its chain
derivatives, the sampled rows of one interval (built once per sample count and mapped over the
intervals of every solver size), the longitudinal rows of a creep sample and of a rest point,
and the chain rule's block products.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca

from planner.timing.nlp_rows import (
    CREEP_KINDS,
    CROSSING_CAP,
    N_VEHICLE,
    creep_crossing,
    interval_derivatives,
    sample_rows,
    spline_coefficients,
    vehicle_dict,
)

# Per interval: the spline coefficients b, d, e (x then y each), the ends lo, hi of its sampled
# stretch (local time) and the vehicle vector followed by the creep speed.
N_COEF = 6
N_CHAIN = N_COEF + 2  # coefficients, lo, hi: what an interval's rows depend on through t
# Rows at the rest points that are not trivially met there.
REST_KINDS = ("drive", "friction_rear", "friction_front")


def spline_and_stretches(t: Any, pts: Any, creep: Any, m: int) -> tuple[Any, Any, Any]:
    """SX coefficients (6, m), sampled stretches [lo; hi] (2, m) and crossings [τ_c; σ_e]."""
    (bs, ds), es = spline_coefficients(pts, t, m)
    coef = ca.vertcat(*[ca.horzcat(bs[j], ds[j], es[j]) for j in range(m)]).T
    acc_end = 2.0 * ds[-1] + 6.0 * es[-1] * t[m - 1]
    tau_c = creep_crossing(2.0 * ds[0], 3.0 * es[0], creep, CROSSING_CAP * t[0])
    sig_e = creep_crossing(-acc_end, 3.0 * es[-1], creep, CROSSING_CAP * t[m - 1])
    lo = ca.vertcat(tau_c, ca.SX.zeros(m - 1, 1))
    hi = t - ca.vertcat(ca.SX.zeros(m - 1, 1), sig_e)
    return coef, ca.horzcat(lo, hi).T, ca.vertcat(tau_c, sig_e)


@cache
def spline_functions(m: int, move: bool = False) -> tuple[Any, Any]:
    """The spline of m intervals as SX functions of (t, points (m+1, 2), creep).

    ``values`` → coefficients (6, m), stretches (2, m), crossings (2); ``chain`` → (8, m·n): per
    interval j (columns j·n to j·n + n − 1) the derivatives of its coefficients, lo and hi in
    the n variables: the m times, and with ``move`` also the interior points (x₁, y₁, x₂, …, in
    that order; n = m + 2(m − 1)). Two functions, so the derivatives of the small rows
    (headings, rest points) never differentiate the chain blocks.
    """
    t = ca.SX.sym("t", m)
    pts = ca.SX.sym("pts", m + 1, 2)
    creep = ca.SX.sym("creep")
    coef, stretch, cross = spline_and_stretches(t, pts, creep, m)
    wrt = ca.vertcat(t, ca.vec(pts[1:m, :].T)) if move else t
    d_coef = ca.jacobian(ca.vec(coef), wrt)  # (6m, n), interval by interval
    d_stretch = ca.jacobian(ca.vec(stretch), wrt)  # (2m, n)
    blocks = [
        ca.vertcat(d_coef[N_COEF * j : N_COEF * (j + 1), :], d_stretch[2 * j : 2 * j + 2, :])
        for j in range(m)
    ]
    values = ca.Function("spline", [t, pts, creep], [coef, stretch, cross])
    chain = ca.Function("spline_chain", [t, pts, creep], [ca.horzcat(*blocks)])
    return values, chain


@cache
def interval_function(k: int) -> Any:
    """(coefficients (6), lo, hi, sample positions (k), speed caps (k), vehicle) → rows (6k),
    ∂rows/∂(c, lo, hi).

    The k samples of one interval at τ = lo + s (hi − lo), rows kind by kind (LATERAL_KINDS), each
    over the k samples. Built once per k and mapped over the intervals of every solver size, so
    building a solver costs about its spline; the Jacobian in t is assembled by the chain rule
    (this block times the spline's ∂(c, lo, hi)/∂t).

    The rows' block is itself a product: a sample's rows depend on (c, lo, hi) only through its
    velocity and acceleration and the interval's jerk, so the rows are differentiated in those
    (6 directions, the samples' columns structurally apart) and multiplied by their sparse
    derivatives in (c, lo, hi): 24 % fewer instructions than differentiating in the 8 directly
    (the same values).
    """
    coef = ca.SX.sym("coef", N_COEF)
    lo, hi = ca.SX.sym("lo"), ca.SX.sym("hi")
    s = ca.SX.sym("s", k)
    cap = ca.SX.sym("cap", k)
    veh = ca.SX.sym("veh", N_VEHICLE + 1)
    vel, acc, jerk = interval_derivatives(coef[0:2].T, coef[2:4].T, coef[4:6].T, lo + s * (hi - lo))
    v_s, a_s, j_s = ca.SX.sym("v", k, 2), ca.SX.sym("a", k, 2), ca.SX.sym("j", 1, 2)
    rows_at = ca.vertcat(
        *sample_rows(v_s, a_s, ca.repmat(j_s, k, 1), vehicle_dict(veh), True, cap=cap)
    )
    derivs = ca.vertcat(ca.vec(v_s), ca.vec(a_s), j_s.T)
    rows_fn = ca.Function(
        "sample_rows", [v_s, a_s, j_s, cap, veh], [rows_at, ca.jacobian(rows_at, derivs)]
    )
    rows, d_rows = rows_fn(vel, acc, jerk[0, :], cap, veh)
    d_derivs = ca.jacobian(
        ca.vertcat(ca.vec(vel), ca.vec(acc), jerk[0, :].T), ca.vertcat(coef, lo, hi)
    )
    return ca.Function(
        f"interval_rows_{k}", [coef, lo, hi, s, cap, veh], [rows, ca.mtimes(d_rows, d_derivs)]
    )


@cache
def sample_function() -> Any:
    """(coefficients (6), τ, vehicle) → the longitudinal rows (CREEP_KINDS) of one sample."""
    coef = ca.SX.sym("coef", N_COEF)
    tau = ca.SX.sym("tau")
    veh = ca.SX.sym("veh", N_VEHICLE + 1)
    vel, acc, jerk = interval_derivatives(coef[0:2].T, coef[2:4].T, coef[4:6].T, tau)
    rows = sample_rows(vel, acc, jerk, vehicle_dict(veh), False)
    return ca.Function("creep_rows", [coef, tau, veh], [ca.vertcat(*rows)])


@cache
def rest_function() -> Any:
    """(acceleration (2), direction of motion (2), vehicle) → the rows of a rest point."""
    acc = ca.SX.sym("acc", 2)
    direction = ca.SX.sym("dir", 2)
    veh = ca.SX.sym("veh", N_VEHICLE + 1)
    zero = ca.SX.zeros(1, 2)
    rows = sample_rows(zero, acc.T, zero, vehicle_dict(veh), False, direction.T)
    kept = [r for kind, r in zip(CREEP_KINDS, rows, strict=True) if kind in REST_KINDS]
    return ca.Function("rest_rows", [acc, direction, veh], [ca.vertcat(*kept)])


@cache
def block_product(rows: int, m: int) -> Any:
    """(A (rows, 8), B (8, m)) → A B, mapped over the intervals of the chain rule."""
    a = ca.MX.sym("a", rows, N_CHAIN)
    b = ca.MX.sym("b", N_CHAIN, m)
    return ca.Function("block_product", [a, b], [ca.mtimes(a, b)])


def chained(rows_jac: Any, chain: Any, rows: int, m: int, n: int) -> Any:
    """∂rows/∂z (n·rows, m) of n intervals from their blocks (rows, 8n) and chains (8, n·m),
    for m variables z."""
    products = block_product(rows, m).map(n)(rows_jac, chain)  # (rows, n·m)
    return ca.vertcat(*ca.horzsplit(products, m))
