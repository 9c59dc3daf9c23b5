"""Stop an SQP run that has stalled at a feasible point (:meth:`StallStop.observe`, also
CasADi's ``iteration_callback`` for ``sqpmethod``).

With the speed zones' limits held over whole stretches, ``sqpmethod`` with limited-memory BFGS
reaches the optimum's total time to 1e-6 within about ten iterations and then spends dozens
more on failed line searches chasing the last 1e-4 of dual infeasibility, which the zone rows'
kinks keep it from meeting (measured: 35 of 45 iterations of a cell route, each one ten
constraint evaluations). The callback ends the run once the iterate meets the sampled rows and
the objective has moved by less than ``rel_tol`` over the last ``window`` iterations: the run's
answer is its last iterate, to within that share of the total time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

#: An SQP iterate whose scaled rows are over by at most this meets them: 1e-4 of a limit, far
#: inside the dense check's tolerance (which decides), where the SQP's own tolerance 1e-7 often
#: stalls at a few 1e-5 with tiny steps (the SQP's runs use it too, as ``sqp.MET``).
FEASIBLE = 1e-4
#: Relative change of the objective over the window below which a feasible run has stalled.
REL_TOL = 1e-6
WINDOW = 3


class StallStop(ca.Callback):
    """``iteration_callback`` of one built solver: returns 1 (stop) once the run has stalled.

    :meth:`reset` before every solve: the history is that of the current run only.
    """

    def __init__(
        self,
        name: str,
        n_x: int,
        lbg: NDArray[np.float64],
        ubg: NDArray[np.float64],
        n_p: int,
        rel_tol: float = REL_TOL,
        window: int = WINDOW,
    ) -> None:
        ca.Callback.__init__(self)
        self._n = {"x": n_x, "f": 1, "g": lbg.size, "lam_x": n_x, "lam_g": lbg.size, "lam_p": n_p}
        self._lbg = np.where(np.isfinite(lbg), lbg, -np.inf)
        self._ubg = ubg
        self._rel_tol = rel_tol
        self._window = window
        names = [str(n) for n in ca.nlpsol_out()]
        self._at_f, self._at_g = names.index("f"), names.index("g")
        self._history: list[float] = []
        self.stopped = False
        self.construct(name, {})

    def reset(self) -> None:
        self._history = []
        self.stopped = False

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> Any:
        return ca.Sparsity.dense(self._n[str(ca.nlpsol_out(i))], 1)

    def eval(self, arg: Sequence[ca.DM]) -> list[Any]:
        f = float(arg[self._at_f])
        g = np.array(arg[self._at_g]).ravel()
        return [1 if self.observe(f, g) else 0]

    def observe(self, f: float, g: NDArray[np.float64]) -> bool:
        """Take one iterate's objective and rows; True (stop) once the run has stalled."""
        over = np.maximum(np.maximum(g - self._ubg, self._lbg - g), 0.0)
        if not np.isfinite(f) or not np.all(np.isfinite(g)) or np.max(over, initial=0.0) > FEASIBLE:
            self._history = []  # the window counts feasible iterates in a row only
            return False
        self._history.append(f)
        if len(self._history) <= self._window:
            return False
        first = self._history[-1 - self._window]
        if abs(first - f) <= self._rel_tol * max(abs(f), 1e-12):
            self.stopped = True
            return True
        return False
