"""An SQP whose QPs hold only the constraint rows that can matter (constraint generation).

The minimum-time problem has few variables (the interval times: at most 48 a bucket) and
thousands of sampled rows (3,575 at 40 intervals, 8 samples), most of them far from their
limits. A dense QP solver's cost grows with rows x variables², so in CasADi's ``sqpmethod``
half of every iteration went into a QP that nearly all rows leave untouched (4.6 of 9 ms at 40
intervals). Here each QP gets the rows within :data:`MARGIN` of their limits; its step is checked
against every row's linearisation, the rows it breaks are added and the QP solved again. A
relaxed convex QP whose solution meets every row is the full QP's solution, so every step is the
full QP's step. ``sqpmethod`` takes no subset of rows per iteration, which is why this loop is
written here; its parts are ``sqpmethod``'s: Powell-damped BFGS of the Lagrangian's Hessian from
the identity, an l1 merit whose penalty stays above the multipliers, backtracking with a merit
memory, and the same statuses.

The Jacobian comes as the chain rule's factors (:mod:`planner.timing.chain_jacobian`): the QPs
take their rows from them, the step's check and the Lagrangian's gradient their products, and
the rows x variables matrix is never assembled (0.84 instead of 1.86 ms an evaluation at 40
intervals).

The QP solver is DAQP, as in ``sqpmethod``, with its primal tolerance tightened: DAQP scales
each row to unit norm, and the rows' gradients reach a few hundred, so its default tolerance
let the QP's steps break rows by 1e-4 of their limits and the iterates never settled. It is
called through its own package, not CasADi's ``conic``: that takes no warm start and a fixed
number of rows (padded), and the QPs of a zoned route, most of their rows near a speed cap, cost
three times an unzoned one's when each builds its active set from nothing.

Same inputs, same outputs: the rows chosen, their order, the QPs and their warm starts depend
only on the run's iterates; nothing is kept from one run to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import daqp
import numpy as np
from numpy.typing import NDArray

from planner.timing.chain_jacobian import ChainJacobian, ChainLayout, DenseJacobian

Jacobian = ChainJacobian | DenseJacobian

#: A row enters an iteration's first QP when it is within this of its bound (rows are scaled
#: by their limits). Rows outside that the step breaks join in the next round.
MARGIN = 0.05
_ROW_TOL = 1e-9  # a linearised row over its bound by more than this joins the QP
_QP_TOL = 1e-6  # a QP's answer may break its rows or bounds by this and count as solved
_MAX_ROUNDS = 8
_ARMIJO = 1e-4
_BACKTRACK = 0.5
_MERIT_MEMORY = 4
#: The status of a run whose QP had no solution (DAQP's answer broke its rows or bounds).
QP_FAILED = "QP_Failed"
_PRIMAL_TOL = 1e-10
_EQUALITY = 5  # DAQP's sense of a row held at its bound (an equality), active from the start


class _Buffered:
    """A CasADi function evaluated in place: inputs and outputs are numpy arrays it keeps."""

    def __init__(self, fn: Any) -> None:
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._buf, self._eval = fn.buffer()
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a.data))
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r.data))

    def __call__(self, *args: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        for slot, value in zip(self.args, args, strict=False):
            slot[:] = value
        self._eval()
        return self.res


def _solve_qp(
    hess: NDArray[np.float64],
    grad: NDArray[np.float64],
    a: NDArray[np.float64],
    lba: NDArray[np.float64],
    uba: NDArray[np.float64],
    lbx: NDArray[np.float64],
    ubx: NDArray[np.float64],
    dual_start: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], bool]:
    """(step, row multipliers, bound multipliers, solved) of the QP over the rows of ``a``.

    ``dual_start`` (the bounds' then the rows' multipliers of the run's last QP) is DAQP's warm
    start: its signs name the working set it starts from, so that the QP of an iterate near the
    last one takes a few active-set changes instead of building its active set again (46 rows
    active at the median QP of a zoned route). Solved means a finite step that meets the rows
    and the bounds."""
    n = grad.size
    upper, lower = np.concatenate([ubx, uba]), np.concatenate([lbx, lba])
    sense = np.where(upper == lower, _EQUALITY, 0).astype(np.int32)
    x, _, _, info = daqp.solve(
        hess, grad, a, upper, lower, sense, primal_tol=_PRIMAL_TOL, dual_start=dual_start
    )
    lam = info["lam"]
    lin = a @ x
    solved = bool(
        np.all(np.isfinite(x))
        and np.all(lin <= uba + _QP_TOL)
        and np.all(lin >= lba - _QP_TOL)
        and np.all(x <= ubx + _QP_TOL)
        and np.all(x >= lbx - _QP_TOL)
    )
    return x, lam[n:], lam[:n], solved


@dataclass
class RunStats:
    """What ``sqpmethod``'s ``stats()`` reports, for the SQP's callers; and the QPs' rows."""

    iter_count: int = 0
    success: bool = False
    return_status: str = ""
    qp_rows: list[int] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "iter_count": self.iter_count,
            "success": self.success,
            "return_status": self.return_status,
        }


class ScreenedSQP:
    """The SQP over one built problem: ``fg`` (x, p) → (f, g) and ``jac_fg`` (x, p) → (f, ∇f,
    g, ∂g/∂x) as CasADi functions, or with ``layout`` (f, ∇f, g, and the Jacobian's factors,
    :class:`planner.timing.chain_jacobian.ChainJacobian`); called like ``sqpmethod`` with x0,
    p, lbx, ubx, lbg, ubg.

    ``stall`` (:class:`planner.timing.stall_stop.StallStop`) sees every iterate and may stop the
    run, as ``sqpmethod``'s iteration callback does. ``initial_hessian`` is the diagonal BFGS
    starts from (the identity if None).
    """

    def __init__(
        self,
        fg: Any,
        jac_fg: Any,
        max_iter: int,
        tol_pr: float,
        tol_du: float,
        max_iter_ls: int,
        min_step_size: float,
        stall: Any = None,
        layout: ChainLayout | None = None,
        initial_hessian: NDArray[np.float64] | None = None,
    ) -> None:
        self._fg, self._jac_fg = _Buffered(fg), _Buffered(jac_fg)
        self.layout = layout
        self.max_iter, self.tol_pr, self.tol_du = max_iter, tol_pr, tol_du
        self.max_iter_ls, self.min_step_size = max_iter_ls, min_step_size
        self.stall = stall
        self.initial_hessian = initial_hessian
        self.last = RunStats()

    def stats(self) -> dict[str, Any]:
        """The last run's ``iter_count``, ``success`` and ``return_status``."""
        return self.last.as_dict()

    def __call__(
        self,
        x0: NDArray[np.float64],
        p: NDArray[np.float64],
        lbx: NDArray[np.float64],
        ubx: NDArray[np.float64],
        lbg: NDArray[np.float64],
        ubg: NDArray[np.float64],
    ) -> dict[str, NDArray[np.float64]]:
        stats = RunStats()
        self.last = stats
        x = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
        f, grad, g, jac = self._jac(x, p)
        lam = np.zeros(g.size)
        lam_x = np.zeros(x.size)
        hess = np.eye(x.size) if self.initial_hessian is None else np.diag(self.initial_hessian)
        sigma = 0.0
        merits: list[float] = []
        equality = lbg == ubg
        # rows a step broke though outside the margin: in every later QP of the run (the
        # iterates move on in the same direction, and each round is a QP solved again)
        added = np.zeros(lbg.size, dtype=bool)
        before: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        warm: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        while True:
            lagrangian = grad + jac.tdot(lam) + lam_x  # its gradient
            if before is not None:  # both gradients with the new multipliers
                hess = _damped_bfgs(hess, x - before[0], lagrangian - before[1])
            over = _violation(g, lbg, ubg)
            if self.stall is not None and self.stall.observe(f, g):
                stats.return_status = "User_Requested_Stop"
                break
            pr = float(np.max(over, initial=0.0))
            du = float(np.max(np.abs(lagrangian), initial=0.0))
            if pr < self.tol_pr and du < self.tol_du:
                stats.success, stats.return_status = True, "Solve_Succeeded"
                break
            if stats.iter_count >= self.max_iter:
                stats.return_status = "Maximum_Iterations_Exceeded"
                break
            step = self._step(
                added, hess, grad, g, jac, lbg, ubg, lbx - x, ubx - x, equality, stats, warm
            )
            if step is None:
                stats.return_status = QP_FAILED
                break
            dx, lam_qp, lam_x_qp = step
            warm = lam_qp, lam_x_qp
            stats.iter_count += 1
            if float(np.max(np.abs(dx), initial=0.0)) < self.min_step_size:
                stats.return_status = "Search_Direction_Becomes_Too_Small"
                break
            # l1 merit; a penalty above every multiplier makes the QP's step a descent direction
            sigma = max(sigma, 1.01 * float(np.max(np.abs(lam_qp), initial=0.0)))
            l1 = float(np.sum(over))
            merits = [*merits, f + sigma * l1][-_MERIT_MEMORY:]
            slope = min(float(grad @ dx) - sigma * l1, 0.0)
            t = 1.0
            for _ in range(self.max_iter_ls):
                f_new, g_new = self._f_g(x + t * dx, p)
                merit = f_new + sigma * float(np.sum(_violation(g_new, lbg, ubg)))
                if math.isfinite(merit) and merit <= max(merits) + _ARMIJO * t * slope:
                    break
                t *= _BACKTRACK
            else:
                t /= _BACKTRACK  # no step was accepted: go on with the last one tried
            lam = (1.0 - t) * lam + t * lam_qp
            lam_x = lam_x_qp
            before = (x, grad + jac.tdot(lam) + lam_x)
            x = np.clip(x + t * dx, lbx, ubx)
            f, grad, g, jac = self._jac(x, p)
        return {"x": x, "f": np.array([f]), "g": g}

    def _jac(
        self, x: NDArray[np.float64], p: NDArray[np.float64]
    ) -> tuple[float, NDArray[np.float64], NDArray[np.float64], Jacobian]:
        out = self._jac_fg(x, p)
        f, grad, g = float(out[0][0]), out[1].copy(), out[2].copy()
        if self.layout is not None:
            return f, grad, g, ChainJacobian.from_buffers(self.layout, *out[3:])
        # (the values come column by column: transposed, a row-major rows x n matrix)
        return f, grad, g, DenseJacobian(out[3].reshape(x.size, g.size).T.copy())

    def _f_g(
        self, x: NDArray[np.float64], p: NDArray[np.float64]
    ) -> tuple[float, NDArray[np.float64]]:
        f, g = self._fg(x, p)
        return float(f[0]), g.copy()

    def _step(
        self,
        added: NDArray[np.bool_],
        hess: NDArray[np.float64],
        grad: NDArray[np.float64],
        g: NDArray[np.float64],
        jac: Jacobian,
        lbg: NDArray[np.float64],
        ubg: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        equality: NDArray[np.bool_],
        stats: RunStats,
        warm: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
        """The full QP's step and the multipliers of every row and bound; None if it fails.

        ``warm`` holds the multipliers of every row and bound of the run's last QP: each QP
        starts from their working set (a round's QP from the round before's).
        Variables whose bounds hold them where they are (a moved position without room) are
        left out of the QP: its cost grows with the square of its variables."""
        chosen = equality | added | (g > ubg - MARGIN) | (g < lbg + MARGIN)
        free = hi > lo
        every = bool(free.all())
        h_free = hess if every else hess[np.ix_(free, free)]
        g_free = grad if every else grad[free]
        for _ in range(_MAX_ROUNDS):
            idx = np.flatnonzero(chosen)
            whole = jac.take(idx)
            rows = whole if every else whole[:, free]
            args = (h_free, g_free, rows, lbg[idx] - g[idx], ubg[idx] - g[idx], lo[free], hi[free])
            start = None if warm is None else np.concatenate([warm[1][free], warm[0][idx]])
            step, lam_rows, lam_free, solved = _solve_qp(*args, start)
            stats.qp_rows.append(idx.size)
            if not solved:
                return None
            dx = np.zeros(grad.size)
            dx[free] = step
            lam = np.zeros(g.size)
            lam[idx] = lam_rows
            # a held variable's bound takes what the step leaves of its stationarity
            lam_x = -(hess @ dx + grad + whole.T @ lam_rows)
            lam_x[free] = lam_free
            lin = g + jac.dot(dx)
            broken = ~chosen & ((lin > ubg + _ROW_TOL) | (lin < lbg - _ROW_TOL))
            if not broken.any():
                return dx, lam, lam_x
            chosen |= broken
            added |= broken
            warm = lam, lam_x
        return None


def _violation(
    g: NDArray[np.float64], lbg: NDArray[np.float64], ubg: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.maximum(np.maximum(g - ubg, lbg - g), 0.0)


def _damped_bfgs(
    hess: NDArray[np.float64], s: NDArray[np.float64], y: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Powell's damped BFGS update: stays positive definite."""
    bs = hess @ s
    sbs = float(s @ bs)
    if not sbs > 1e-300:
        return hess
    sy = float(s @ y)
    if sy < 0.2 * sbs:
        theta = 0.8 * sbs / (sbs - sy)
        y = theta * y + (1.0 - theta) * bs
        sy = float(s @ y)
    if not sy > 1e-300:
        return hess
    return hess - np.outer(bs, bs) / sbs + np.outer(y, y) / sy
