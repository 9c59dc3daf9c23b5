"""The constraint Jacobian of the minimum-time problem as the chain rule's factors.

Every sampled row of interval j depends on the times (and moved positions) only through that
interval's 8 spline quantities (coefficients, ends of the sampled stretch): its Jacobian row is
its 8-wide block times the interval's 8 x n chain (:mod:`planner.timing.min_time_model`).
Assembled, the Jacobian is rows x n dense (3,575 x 40 at 40 intervals); building it took 1.9 ms
of an evaluation whose values take 0.12 ms. The screened SQP never needs it whole: its QPs take
a few hundred rows, the check of a step needs J·dx and the Lagrangian's gradient Jᵀλ, which the
factors give in a fraction of the products (J·dx = blocks · (chain · dx)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.timing.nlp_blocks import N_CHAIN


@dataclass(frozen=True)
class ChainLayout:
    """Row counts of the factors: the small rows (heading, rest, creep; dense), the sampled
    rows per interval, the jerk rows per interior knot, the intervals and the variables."""

    small: int
    per_interval: int
    per_knot: int
    intervals: int
    variables: int


class ChainJacobian:
    """J from its factors: ``small`` (s, n), ``blocks`` (m, r, 8), ``knots`` (m − 1, q, 8) and
    ``chains`` (m, 8, n); rows ordered small, interval by interval, knot by knot."""

    def __init__(
        self,
        layout: ChainLayout,
        small: NDArray[np.float64],
        blocks: NDArray[np.float64],
        knots: NDArray[np.float64],
        chains: NDArray[np.float64],
    ) -> None:
        self.layout = layout
        self.small, self.blocks, self.knots, self.chains = small, blocks, knots, chains
        m, r, q = layout.intervals, layout.per_interval, layout.per_knot
        self._at_blocks = layout.small
        self._at_knots = layout.small + m * r
        self.shape = (self._at_knots + (m - 1) * q, layout.variables)

    @classmethod
    def from_buffers(
        cls,
        layout: ChainLayout,
        small: NDArray[np.float64],
        blocks: NDArray[np.float64],
        knots: NDArray[np.float64],
        chains: NDArray[np.float64],
    ) -> ChainJacobian:
        """From CasADi's column-major values of the (s, n), (r, 8m), (q, 8(m − 1)) and
        (8, m n) matrices."""
        s, r, q = layout.small, layout.per_interval, layout.per_knot
        m, n = layout.intervals, layout.variables
        c = N_CHAIN
        return cls(
            layout,
            small.reshape(n, s).T.copy(),
            blocks.reshape(m, c, r).transpose(0, 2, 1).copy(),
            knots.reshape(m - 1, c, q).transpose(0, 2, 1).copy(),
            chains.reshape(m, n, c).transpose(0, 2, 1).copy(),
        )

    def dot(self, dx: NDArray[np.float64]) -> NDArray[np.float64]:
        """J · dx."""
        moved = self.chains @ dx  # (m, 8)
        return np.concatenate(
            [
                self.small @ dx,
                np.einsum("jrc,jc->jr", self.blocks, moved).ravel(),
                np.einsum("jqc,jc->jq", self.knots, moved[:-1]).ravel(),
            ]
        )

    def tdot(self, lam: NDArray[np.float64]) -> NDArray[np.float64]:
        """Jᵀ · lam."""
        m, r, q = self.layout.intervals, self.layout.per_interval, self.layout.per_knot
        on_blocks = lam[self._at_blocks : self._at_knots].reshape(m, r)
        on_knots = lam[self._at_knots :].reshape(m - 1, q)
        pulled = np.einsum("jrc,jr->jc", self.blocks, on_blocks)
        pulled[:-1] += np.einsum("jqc,jq->jc", self.knots, on_knots)
        return self.small.T @ lam[: self._at_blocks] + np.einsum("jcn,jc->n", self.chains, pulled)

    def take(self, idx: NDArray[np.int_]) -> NDArray[np.float64]:
        """The rows ``idx`` (ascending) of J, dense (len(idx), n)."""
        r, q = self.layout.per_interval, self.layout.per_knot
        out = np.empty((idx.size, self.layout.variables))
        small = idx < self._at_blocks
        out[small] = self.small[idx[small]]
        inner = ~small & (idx < self._at_knots)
        i = idx[inner] - self._at_blocks
        j, row = i // r, i % r
        out[inner] = np.einsum("sc,scn->sn", self.blocks[j, row], self.chains[j])
        at_knot = idx >= self._at_knots
        i = idx[at_knot] - self._at_knots
        j, row = i // q, i % q
        out[at_knot] = np.einsum("sc,scn->sn", self.knots[j, row], self.chains[j])
        return out


class DenseJacobian:
    """J given whole (rows, n): the same interface as :class:`ChainJacobian`."""

    def __init__(self, matrix: NDArray[np.float64]) -> None:
        self.matrix = matrix
        self.shape = matrix.shape

    def dot(self, dx: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.matrix @ dx

    def tdot(self, lam: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.matrix.T @ lam

    def take(self, idx: NDArray[np.int_]) -> NDArray[np.float64]:
        return self.matrix[idx]
