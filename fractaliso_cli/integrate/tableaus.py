"""Embedded Runge–Kutta tableaus, taken from scipy so that the coefficients are not retyped.

Both methods are first-same-as-last: ``K`` has ``n_stages + 1`` rows, the last one being
F(y_new), which the error estimate uses and the next step reuses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop
from scipy.integrate._ivp.rk import RK45 as _RK45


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


def _lin(terms: list[tuple[float, str]]) -> str:
    """A literal linear combination 'c1 * x1 + c2 * x2', zero coefficients left out."""
    parts = [f"{c!r} * {x}" for c, x in terms if c != 0.0]
    return " + ".join(parts) if parts else "0.0"


def _term(b: float, i: int, cos: str, sin: str, complex_observable: bool) -> list[str]:
    """Lines adding b g_i e^{-iθ} to (re, im), e^{-iθ} = cos - i sin: for real g as
    b g cos and -b g sin; for complex g = u + iv as b(u cos + v sin) and b(v cos - u sin)."""
    if not complex_observable:
        return [f"    re += {b!r} * gst[{i}] * {cos}", f"    im -= {b!r} * gst[{i}] * {sin}"]
    return [f"    c_, s_ = {cos}, {sin}",
            f"    re += {b!r} * (gst[{i}] * c_ + gst[STRIDE + {i}] * s_)",
            f"    im += {b!r} * (gst[STRIDE + {i}] * c_ - gst[{i}] * s_)"]


def unrolled_source(tab: Tableau, complex_observable: bool = False) -> str:
    """Source of the stage, error and quadrature functions of ``tab`` with literal coefficients.

    Written out like Hairer's Fortran/C codes: one loop over components per stage and zero
    entries omitted, so numba compiles straight-line arithmetic instead of loops over the
    tableau.  Functions (suffix = tableau name in lower case):

    ``_attempt_<m>(y, h, p, K, ytmp, ynew, gst, obs, sysid)``: one step (the template's
    _attempt); ``sysid`` selects the model (0) or its variational system (1).
    ``_error_terms_<m>(K, k)``: the error combinations (E·K[:, k], E3·K[:, k]).
    ``_quad_<m>(gst, t, h, omega, acc)``: adds h Σ b_i g_i e^{-i omega (t + c_i h)} to acc,
    g_i = gst[i] (+ i gst[STRIDE + i] if ``complex_observable``).
    """
    m = tab.name.lower()
    s = tab.n_stages
    lines = ["@njit(cache=True, nogil=True)",
             f"def _attempt_{m}(y, h, p, K, ytmp, ynew, gst, obs, sysid):",
             "    n = y.shape[0]",
             "    _observe(y, p, obs, gst, 0)"]
    for i in range(1, s):
        combo = _lin([(float(tab.A[i, j]), f"K[{j}, k]") for j in range(i)])
        lines += ["    for k in range(n):",
                  f"        ytmp[k] = y[k] + h * ({combo})",
                  f"    _observe(ytmp, p, obs, gst, {i})",
                  f"    _f(ytmp, p, K[{i}], sysid)"]
    combo = _lin([(float(tab.B[j]), f"K[{j}, k]") for j in range(s)])
    lines += ["    for k in range(n):",
              f"        ynew[k] = y[k] + h * ({combo})",
              f"    _f(ynew, p, K[{s}], sysid)",
              "", "",
              "@njit(cache=True, nogil=True)",
              f"def _error_terms_{m}(K, k):",
              f"    return ({_lin([(float(tab.E[j]), f'K[{j}, k]') for j in range(s + 1)])}, "
              f"{_lin([(float(tab.E3[j]), f'K[{j}, k]') for j in range(s + 1)])})",
              "", "",
              "@njit(cache=True, nogil=True)",
              f"def _quad_{m}(gst, t, h, omega, acc):",
              "    re = 0.0",
              "    im = 0.0"]
    for i in range(s):
        b, c = float(tab.B[i]), float(tab.C[i])
        if b != 0.0:
            lines += [f"    ang = omega * (t + {c!r} * h)",
                      *_term(b, i, "math.cos(ang)", "math.sin(ang)", complex_observable)]
    lines += ["    acc[0] += h * re",
              "    acc[1] += h * im",
              ""]
    direct = "\n".join(lines) + "\n"
    # Same sum with one cos/sin per step: e^{-iω(t + c h)} = e^{-iωt} e^{-iωch}, the second
    # factor by its Taylor series while |ω h| <= SMALL_ANGLE (terms to order 15: error < 1e-21).
    fast = ["@njit(cache=True, nogil=True)",
            f"def _quad_{m}(gst, t, h, omega, acc):",
            "    x = omega * h",
            "    if abs(x) > SMALL_ANGLE:",
            f"        _quad_direct_{m}(gst, t, h, omega, acc)",
            "        return",
            "    ct = math.cos(omega * t)",
            "    st = math.sin(omega * t)",
            "    re = 0.0",
            "    im = 0.0"]
    for i in range(s):
        b, c = float(tab.B[i]), float(tab.C[i])
        if b != 0.0:
            fast += [f"    cs, sn = _cis_small({c!r} * x)",
                     *_term(b, i, "(ct * cs - st * sn)", "(st * cs + ct * sn)",
                            complex_observable)]
    fast += ["    acc[0] += h * re",
             "    acc[1] += h * im",
             ""]
    return direct.replace(f"def _quad_{m}(", f"def _quad_direct_{m}(") + "\n\n" + \
        "\n".join(fast) + "\n"
