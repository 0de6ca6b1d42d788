"""Embedded Runge–Kutta tableaus, taken from scipy so that the coefficients are not retyped.

Both methods are first-same-as-last: ``K`` has ``n_stages + 1`` rows, the last one being
F(y_new), which the error estimate uses and the next step reuses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop
from scipy.integrate._ivp.rk import RK45 as _RK45

METHOD_IDS = {"RK45": 0, "DOP853": 1}
"""Method name (as in configs and scipy) -> integer id passed to the kernels."""


@dataclass(frozen=True)
class Tableau:
    name: str
    order: int
    error_order: int
    A: np.ndarray  # (n_stages, n_stages)
    B: np.ndarray  # (n_stages,)
    C: np.ndarray  # (n_stages,)
    E: np.ndarray  # (n_stages + 1,) single error estimate (RK45) or the 5th-order one (DOP853)
    E3: np.ndarray  # (n_stages + 1,) DOP853's 3rd-order estimate; zeros for RK45

    @property
    def n_stages(self) -> int:
        return len(self.B)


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

TABLEAUS = {"RK45": RK45, "DOP853": DOP853}
