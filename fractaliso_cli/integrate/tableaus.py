"""Embedded Runge–Kutta methods as data: a method is its tableau.

Every method is first-same-as-last: ``K`` has ``n_stages + 1`` rows, the last one being
F(y_new), which the error estimate uses and the next step reuses.  The kernels are generated
from these arrays (:mod:`.unrolled`): the stage count, the observable's stage buffer and the
step-control exponents all follow from the tableau, and a kernel module is compiled for the
one method a run uses.  Adding a method is one entry in ``TABLEAUS``.

Dormand–Prince's coefficients are scipy's (so that they are not retyped); Tsitouras's are
those of his paper as printed to double precision (the values DifferentialEquations.jl uses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop
from scipy.integrate._ivp.rk import RK45 as _RK45


@dataclass(frozen=True)
class Tableau:
    """``order`` of the solution, ``error_order`` of the embedded estimate (the step control's
    exponent is −1/(error_order + 1), as in scipy)."""

    name: str
    order: int
    error_order: int
    A: np.ndarray  # (n_stages, n_stages)
    B: np.ndarray  # (n_stages,)
    C: np.ndarray  # (n_stages,)
    E: np.ndarray  # (n_stages + 1,) the error estimate (DOP853: its 5th-order one)
    E3: np.ndarray  # (n_stages + 1,) DOP853's 3rd-order estimate; zeros for the others

    @property
    def n_stages(self) -> int:
        return len(self.B)

    @property
    def blended_error(self) -> bool:
        """Whether the error norm is Hairer's blend of two estimates (DOP853)."""
        return bool(np.any(self.E3 != 0.0))

    @property
    def error_exponent(self) -> float:
        """The step factor is SAFETY * err**error_exponent (scipy's rule)."""
        return -1.0 / (self.error_order + 1)

    @property
    def start_exponent(self) -> float:
        """Hairer's first step (0.01 / max(d1, d2))**start_exponent (scipy's rule)."""
        return 1.0 / (self.error_order + 1)


# Dormand–Prince 5(4), MATLAB's ode45, which the paper used (Appendix C).
RK45 = Tableau(
    "RK45", 5, 4,
    np.ascontiguousarray(_RK45.A, dtype=np.float64),
    np.ascontiguousarray(_RK45.B, dtype=np.float64),
    np.ascontiguousarray(_RK45.C, dtype=np.float64),
    np.ascontiguousarray(_RK45.E, dtype=np.float64),
    np.zeros(len(_RK45.E)),
)

# Dormand–Prince 8(5,3) (Hairer's DOP853), for tight tolerances such as Lorenz's rtol 1e-9.
DOP853 = Tableau(
    "DOP853", 8, 7,
    np.ascontiguousarray(_dop.A[: _dop.N_STAGES, : _dop.N_STAGES], dtype=np.float64),
    np.ascontiguousarray(_dop.B, dtype=np.float64),
    np.ascontiguousarray(_dop.C[: _dop.N_STAGES], dtype=np.float64),
    np.ascontiguousarray(_dop.E5, dtype=np.float64),
    np.ascontiguousarray(_dop.E3, dtype=np.float64),
)


def _tsitouras() -> Tableau:
    """Tsitouras 5(4) (Comput. Math. Appl. 62, 770 (2011), Table 1): 6 stages + FSAL, the
    default method of DifferentialEquations.jl."""
    c = [0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0]
    rows = [[],
            [0.161],
            [-0.008480655492356989, 0.335480655492357],
            [2.8971530571054935, -6.359448489975075, 4.3622954328695815],
            [5.325864828439257, -11.748883564062828, 7.4955393428898365,
             -0.09249506636175525],
            [5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401,
             -0.028269050394068383]]
    b = [0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742,
         -3.290069515436081, 2.324710524099774]
    # b - b̂ over the six stages and F(y_new) (the paper's error estimate)
    e = [-0.00178001105222577714, -0.0008164344596567469, 0.007880878010261995,
         -0.1447110071732629, 0.5823571654525552, -0.45808210592918697, 1.0 / 66.0]
    a = np.zeros((6, 6))
    for i, row in enumerate(rows):
        a[i, :len(row)] = row
    return Tableau("Tsit5", 5, 4, a, np.array(b), np.array(c), np.array(e), np.zeros(7))


TSIT5 = _tsitouras()

TABLEAUS = {"RK45": RK45, "DOP853": DOP853, "Tsit5": TSIT5}
"""Method name (as in configs) -> its tableau."""

METHODS = tuple(TABLEAUS)
