"""Bursting neuron models of Appendix B: modified Morris-Lecar (square-wave, elliptic,
parabolic), Hindmarsh-Rose, FitzHugh-Rinzel and Plant (Sec. IV, Appendix B.1-B.4).

Equations and defaults follow the printed paper except where the project errata sheet
corrects it; every such place carries an "errata N" comment (N = item of the sheet).  The
paper's simulation settings (observable g, omega0, horizon T, tolerances) are Table
table_simu of Appendix C.
"""

from __future__ import annotations

from numba import njit

from ..integrate import vmath
from ..paper import OMEGA0, REFERENCE
from .base import Model, ReferenceCycle
from .registry import register

# tanh, cosh, sinh, exp and expm1 are vmath's (vectorizable across lanes, within 0.62 ulp).
# numba keys the cached functions below on this file only: this is the digest of the vmath.py
# they inline, and tests/test_vmath.py fails when the two differ.
VMATH_DIGEST = "2e2a7d230e219007"

# Accurate cycle values: DOP853 at rtol 1e-11/atol 1e-12 with Poincaré-section root finding,
# computed for this project (team errata sheet, "Reference cycle values"); the paper prints
# 5-7 digits of omega0.
_ERRATA = "DOP853 rtol 1e-11, Poincaré section (project errata sheet)"


# --------------------------------------------------------------------------------------
# Modified Morris-Lecar (Appendix B.1, Table I)
# --------------------------------------------------------------------------------------
#
# C V' = -gCa m_inf(V) (V - VCa) - gK n (V - VK) - gL (V - VL) - gKCa z(h) (V - VK)
#        [- gCaS s (V - VCa)] + I
# n'   = phi (w_inf(V) - n) / tau(V),   tau(V) = 1 / cosh((V - V3) / (2 V4))
# h'   = eps1 (-mu gCa m_inf(V) (V - VCa) - h)
# s'   = eps2 (s_inf(V) - s) / tau_s                                  (parabolic only)
# m_inf, w_inf, s_inf = 0.5 (1 + tanh((V - V1|3|5) / V2|4|6)),  z(h) = h / (Ca0 + h)

# Table I of the paper, in the order of the parameter vector (ml3_* read the first 17 entries,
# ml4_* all 22).  "gCas" of the table is gCaS (errata 11); the last five are parabolic only.
# fmt: off
_ML_TABLE = (
    # name    square-wave  elliptic  parabolic
    ("C",       17.8,       10.0,     1.0),
    ("gCa",      4.0,        4.0,     4.0),
    ("gK",       8.0,        8.0,     8.0),
    ("gL",       2.0,        2.0,     2.0),
    ("VK",     -84.0,      -84.0,   -84.0),
    ("VL",     -60.0,      -60.0,   -60.0),
    ("VCa",    120.0,      120.0,   120.0),
    ("I",       45.0,      120.0,    65.0),
    ("gKCa",     0.25,       0.75,    1.0),
    ("phi",      0.25,       0.04,    1.333),
    ("eps1",     0.005,      0.002,   0.02),
    ("mu",       0.2,        0.3,     0.025),
    ("Ca0",     10.0,       18.0,     1.0),
    ("V1",      -1.2,       -1.2,    -1.2),
    ("V2",      18.0,       18.0,    18.0),
    ("V3",      12.0,        2.0,    12.0),
    ("V4",      17.4,       30.0,    17.4),
    ("eps2",    None,       None,     0.02),   # errata 11: eps2 = 0 -> no s in SW and E
    ("tau_s",   None,       None,     0.05),
    ("gCaS",    None,       None,     1.0),
    ("V5",      None,       None,    12.0),
    ("V6",      None,       None,    24.0),
)
# fmt: on


def _ml_defaults(column: int) -> dict[str, float]:
    """Table I column (1 square-wave, 2 elliptic, 3 parabolic) as an ordered dict."""
    return {row[0]: row[column] for row in _ML_TABLE if row[column] is not None}


@njit(cache=True)
def ml3_rhs(x, p, dx):
    # errata 11: square-wave and elliptic regimes have eps2 = 0 and no gCaS current, so the
    # state is 3-D (V, n, h).
    C, gCa, gK, gL, VK = p[0], p[1], p[2], p[3], p[4]
    VL, VCa, I, gKCa = p[5], p[6], p[7], p[8]
    phi, eps1, mu, Ca0 = p[9], p[10], p[11], p[12]
    V1, V2, V3, V4 = p[13], p[14], p[15], p[16]
    V, n, h = x[0], x[1], x[2]
    minf = 0.5 * (1.0 + vmath.tanh((V - V1) / V2))
    winf = 0.5 * (1.0 + vmath.tanh((V - V3) / V4))
    z = h / (Ca0 + h)
    ICa = gCa * minf * (V - VCa)
    dx[0] = (-ICa - gK * n * (V - VK) - gL * (V - VL) - gKCa * z * (V - VK) + I) / C
    # errata 10: the paper's "cosh^-1" in tau(V) is 1/cosh, so 1/tau = cosh(.)
    dx[1] = phi * (winf - n) * vmath.cosh((V - V3) / (2.0 * V4))
    dx[2] = eps1 * (-mu * ICa - h)


@njit(cache=True)
def ml3_jac(x, p, J):
    C, gCa, gK, gL, VK = p[0], p[1], p[2], p[3], p[4]
    VCa, gKCa = p[6], p[8]  # VL = p[5] and I = p[7] do not enter J
    phi, eps1, mu, Ca0 = p[9], p[10], p[11], p[12]
    V1, V2, V3, V4 = p[13], p[14], p[15], p[16]
    V, n, h = x[0], x[1], x[2]
    tm = vmath.tanh((V - V1) / V2)
    tw = vmath.tanh((V - V3) / V4)
    minf = 0.5 * (1.0 + tm)
    dminf = 0.5 * (1.0 - tm * tm) / V2
    winf = 0.5 * (1.0 + tw)
    dwinf = 0.5 * (1.0 - tw * tw) / V4
    z = h / (Ca0 + h)
    dz = Ca0 / ((Ca0 + h) * (Ca0 + h))
    u = (V - V3) / (2.0 * V4)
    ch = vmath.cosh(u)
    sh = vmath.sinh(u)
    dICa = gCa * (dminf * (V - VCa) + minf)  # d/dV of gCa m_inf(V) (V - VCa)
    J[0, 0] = (-dICa - gK * n - gL - gKCa * z) / C
    J[0, 1] = -gK * (V - VK) / C
    J[0, 2] = -gKCa * dz * (V - VK) / C
    J[1, 0] = phi * (dwinf * ch + (winf - n) * sh / (2.0 * V4))
    J[1, 1] = -phi * ch
    J[1, 2] = 0.0
    J[2, 0] = -eps1 * mu * dICa
    J[2, 1] = 0.0
    J[2, 2] = -eps1


@njit(cache=True)
def ml4_rhs(x, p, dx):
    C, gCa, gK, gL, VK = p[0], p[1], p[2], p[3], p[4]
    VL, VCa, I, gKCa = p[5], p[6], p[7], p[8]
    phi, eps1, mu, Ca0 = p[9], p[10], p[11], p[12]
    V1, V2, V3, V4 = p[13], p[14], p[15], p[16]
    eps2, tau_s, gCaS, V5, V6 = p[17], p[18], p[19], p[20], p[21]
    V, n, h, s = x[0], x[1], x[2], x[3]
    minf = 0.5 * (1.0 + vmath.tanh((V - V1) / V2))
    winf = 0.5 * (1.0 + vmath.tanh((V - V3) / V4))
    sinf = 0.5 * (1.0 + vmath.tanh((V - V5) / V6))
    z = h / (Ca0 + h)
    ICa = gCa * minf * (V - VCa)
    dx[0] = (
        -ICa - gK * n * (V - VK) - gL * (V - VL) - gKCa * z * (V - VK) - gCaS * s * (V - VCa) + I
    ) / C
    # errata 10: 1/tau(V) = cosh((V - V3) / (2 V4))
    dx[1] = phi * (winf - n) * vmath.cosh((V - V3) / (2.0 * V4))
    # errata 11: h is driven by the fast Ca current only (no gCaS term)
    dx[2] = eps1 * (-mu * ICa - h)
    # errata 11: s' = eps2 (s_inf - s) / tau_s literally (rate 0.02 / 0.05 = 0.4 per ms)
    dx[3] = eps2 * (sinf - s) / tau_s


@njit(cache=True)
def ml4_jac(x, p, J):
    C, gCa, gK, gL, VK = p[0], p[1], p[2], p[3], p[4]
    VCa, gKCa = p[6], p[8]  # VL = p[5] and I = p[7] do not enter J
    phi, eps1, mu, Ca0 = p[9], p[10], p[11], p[12]
    V1, V2, V3, V4 = p[13], p[14], p[15], p[16]
    eps2, tau_s, gCaS, V5, V6 = p[17], p[18], p[19], p[20], p[21]
    V, n, h, s = x[0], x[1], x[2], x[3]
    tm = vmath.tanh((V - V1) / V2)
    tw = vmath.tanh((V - V3) / V4)
    ts = vmath.tanh((V - V5) / V6)
    minf = 0.5 * (1.0 + tm)
    dminf = 0.5 * (1.0 - tm * tm) / V2
    winf = 0.5 * (1.0 + tw)
    dwinf = 0.5 * (1.0 - tw * tw) / V4
    dsinf = 0.5 * (1.0 - ts * ts) / V6
    z = h / (Ca0 + h)
    dz = Ca0 / ((Ca0 + h) * (Ca0 + h))
    u = (V - V3) / (2.0 * V4)
    ch = vmath.cosh(u)
    sh = vmath.sinh(u)
    dICa = gCa * (dminf * (V - VCa) + minf)
    J[0, 0] = (-dICa - gK * n - gL - gKCa * z - gCaS * s) / C
    J[0, 1] = -gK * (V - VK) / C
    J[0, 2] = -gKCa * dz * (V - VK) / C
    J[0, 3] = -gCaS * (V - VCa) / C
    J[1, 0] = phi * (dwinf * ch + (winf - n) * sh / (2.0 * V4))
    J[1, 1] = -phi * ch
    J[1, 2] = 0.0
    J[1, 3] = 0.0
    J[2, 0] = -eps1 * mu * dICa
    J[2, 1] = 0.0
    J[2, 2] = -eps1
    J[2, 3] = 0.0
    J[3, 0] = eps2 * dsinf / tau_s
    J[3, 1] = 0.0
    J[3, 2] = 0.0
    J[3, 3] = -eps2 / tau_s


_ML_SUMMARY = (
    "C V' = -gCa m_inf(V)(V-VCa) - gK n (V-VK) - gL (V-VL) - gKCa h/(Ca0+h) (V-VK) + I,  "
    "n' = phi (w_inf(V)-n) cosh((V-V3)/(2 V4)),  h' = eps1 (-mu gCa m_inf(V)(V-VCa) - h)   "
    "(paper Appendix B.1, Table I, {regime} column; 3-D since eps2 = 0)"
)

register(
    Model(
        name="ml_square_wave",
        kind="ode",
        title="Modified Morris-Lecar, square-wave bursting",
        summary=_ML_SUMMARY.format(regime="square-wave"),
        variables=("V", "n", "h"),
        parameters=_ml_defaults(1),
        module=__name__,
        rhs_name="ml3_rhs",
        jac_name="ml3_jac",
        observable="n",
        # errata 12: the printed parameters do not give the paper's omega0 (0.41% off); we keep
        # the printed parameters and the paper's value here, and the computed one in
        # `reference` (both declared in paper.py).
        omega0_paper=OMEGA0["ml_square_wave"],
        horizon=3500.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:ml_square_wave"].value, 705.48072358,
            (-0.28706003, 0.35684003, 9.2778674), _ERRATA
        ),
        domain_radius=1e4,
    )
)

register(
    Model(
        name="ml_elliptic",
        kind="ode",
        title="Modified Morris-Lecar, elliptic bursting",
        summary=_ML_SUMMARY.format(regime="elliptic"),
        variables=("V", "n", "h"),
        parameters=_ml_defaults(2),
        module=__name__,
        rhs_name="ml3_rhs",
        jac_name="ml3_jac",
        observable="h",
        omega0_paper=OMEGA0["ml_elliptic"],
        horizon=8500.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:ml_elliptic"].value, 1697.6109208,
            (28.880195, 0.30682884, 16.315367), _ERRATA
        ),
        domain_radius=1e4,
    )
)

register(
    Model(
        name="ml_parabolic",
        kind="ode",
        title="Modified Morris-Lecar, parabolic bursting",
        summary=(
            "C V' = -gCa m_inf(V)(V-VCa) - gK n (V-VK) - gL (V-VL) - gKCa h/(Ca0+h) (V-VK) "
            "- gCaS s (V-VCa) + I,  n' = phi (w_inf(V)-n) cosh((V-V3)/(2 V4)),  "
            "h' = eps1 (-mu gCa m_inf(V)(V-VCa) - h),  s' = eps2 (s_inf(V)-s)/tau_s   "
            "(paper Appendix B.1, Table I, parabolic column)"
        ),
        variables=("V", "n", "h", "s"),
        parameters=_ml_defaults(3),
        module=__name__,
        rhs_name="ml4_rhs",
        jac_name="ml4_jac",
        observable="n",
        omega0_paper=OMEGA0["ml_parabolic"],
        horizon=500.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:ml_parabolic"].value,
            83.627802701,
            (7.6044143, 0.39470117, 1.5068971, 0.22902884),
            _ERRATA,
        ),
        domain_radius=1e4,
    )
)


# --------------------------------------------------------------------------------------
# Hindmarsh-Rose (Appendix B.2)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def hr_rhs(x, p, dx):
    a, b, c, d, r, sigma, V0, I = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]
    V, n, h = x[0], x[1], x[2]
    dx[0] = n - a * V * V * V + b * V * V - h + I
    dx[1] = c - d * V * V - n
    dx[2] = r * (sigma * (V - V0) - h)


@njit(cache=True)
def hr_jac(x, p, J):
    a, b, d, r, sigma = p[0], p[1], p[3], p[4], p[5]  # c, V0, I do not enter J
    V = x[0]
    J[0, 0] = -3.0 * a * V * V + 2.0 * b * V
    J[0, 1] = 1.0
    J[0, 2] = -1.0
    J[1, 0] = -2.0 * d * V
    J[1, 1] = -1.0
    J[1, 2] = 0.0
    J[2, 0] = r * sigma
    J[2, 1] = 0.0
    J[2, 2] = -r


register(
    Model(
        name="hindmarsh_rose",
        kind="ode",
        title="Hindmarsh-Rose, square-wave bursting",
        summary=(
            "V' = n - a V^3 + b V^2 - h + I,  n' = c - d V^2 - n,  h' = r (sigma (V - V0) - h)   "
            "(paper Appendix B.2)"
        ),
        variables=("V", "n", "h"),
        parameters={
            "a": 1.0,
            "b": 3.0,
            "c": 1.0,
            "d": 5.0,
            "r": 0.001,
            "sigma": 4.0,
            "V0": -1.6,
            "I": 2.0,
        },
        module=__name__,
        rhs_name="hr_rhs",
        jac_name="hr_jac",
        observable="n",
        omega0_paper=OMEGA0["hindmarsh_rose"],
        horizon=2000.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:hindmarsh_rose"].value, 430.77561173,
            (0.46002647, -5.3083631, 1.9283602), _ERRATA
        ),
        domain_radius=1e3,
    )
)


# --------------------------------------------------------------------------------------
# FitzHugh-Rinzel (Appendix B.3)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def fr_rhs(x, p, dx):
    I, a, b, c, d, delta, mu = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    V, w, y = x[0], x[1], x[2]
    dx[0] = V - V * V * V / 3.0 - w + y + I
    dx[1] = delta * (a + V - b * w)
    dx[2] = mu * (c - V - d * y)


@njit(cache=True)
def fr_jac(x, p, J):
    b, d, delta, mu = p[2], p[4], p[5], p[6]  # I, a, c do not enter J
    V = x[0]
    J[0, 0] = 1.0 - V * V
    J[0, 1] = -1.0
    J[0, 2] = 1.0
    J[1, 0] = delta
    J[1, 1] = -delta * b
    J[1, 2] = 0.0
    J[2, 0] = -mu
    J[2, 1] = 0.0
    J[2, 2] = -mu * d


register(
    Model(
        name="fitzhugh_rinzel",
        kind="ode",
        title="FitzHugh-Rinzel, elliptic bursting",
        summary=(
            "V' = V - V^3/3 - w + y + I,  w' = delta (a + V - b w),  y' = mu (c - V - d y)   "
            "(paper Appendix B.3; c = -0.9, mu = 0.001 as printed)"
        ),
        variables=("V", "w", "y"),
        parameters={
            "I": 0.3125,
            "a": 0.7,
            "b": 0.8,
            "c": -0.9,
            "d": 1.0,
            "delta": 0.08,
            "mu": 0.001,
        },
        module=__name__,
        rhs_name="fr_rhs",
        jac_name="fr_jac",
        observable="y",
        omega0_paper=OMEGA0["fitzhugh_rinzel"],
        horizon=4000.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:fitzhugh_rinzel"].value,
            764.56032215, (-1.0174352, -0.34358703, 0.0071473010), _ERRATA
        ),
        domain_radius=1e3,
    )
)


# --------------------------------------------------------------------------------------
# Plant (Appendix B.4), with the corrections of errata items 1-9
# --------------------------------------------------------------------------------------
#
# C V' = -gNa m_inf(V)^3 h (V - VNa) - gCa x (V - VCa)
#        - (gK n^4 + gKCa c / (0.5 + c)) (V - VK) - gL (V - VL)
# n'   = (n_inf(V) - n) / tau_n(V),  h' = (h_inf(V) - h) / tau_h(V)
# x'   = (x_inf(V) - x) / tau_x,     c' = f (k1 x (VCa - V) - c)
# w_inf = alpha_w / (alpha_w + beta_w),  tau_w = tau_scale / (alpha_w + beta_w),
# alpha/beta evaluated at Vs = (127 V + 8265) / 105,  x_inf(V) = 1 / (exp(-0.15 (V + 50)) + 1).
# The gate equations are written in the equivalent rate form
#     w' = (alpha_w (1 - w) - beta_w w) / tau_scale.

_VS_SLOPE = 127.0 / 105.0
_VS_SHIFT = 8265.0 / 105.0
_SERIES_U = 1e-3


@njit(cache=True, inline="always")
def _xexpm1(u):
    """u / (exp(u) - 1) and its derivative, without the removable 0/0 at u = 0 (errata 7).

    Branch-free, so that the lanes vectorize: every form is computed and one is selected.
    """
    # Bernoulli series u/(e^u - 1) = 1 - u/2 + u^2/12 - u^4/720 + u^6/30240 - ... for small u
    u2 = u * u
    series = 1.0 - 0.5 * u + u2 * (1.0 / 12.0 - u2 * (1.0 / 720.0 - u2 / 30240.0))
    series_der = -0.5 + u * (1.0 / 6.0 - u2 * (1.0 / 180.0 - u2 / 5040.0))
    small = abs(u) < _SERIES_U
    # exp and expm1 of -|u|: no overflow for large u
    a = -abs(u)
    e = vmath.exp(a)
    em1 = -1.0 if small else vmath.expm1(a)  # never 0 where it divides
    if u > 0.0:
        den = -em1  # 1 - e^-u
        val = u * e / den
        der = e * (den - u) / (den * den)
    else:
        val = u / em1
        der = (em1 - u * e) / (em1 * em1)
    if small:
        return series, series_der
    return val, der


@njit(cache=True)
def plant_rhs(x, p, dx):
    C, gNa, gCa, gK, gL, gKCa = p[0], p[1], p[2], p[3], p[4], p[5]
    VNa, VCa, VK, VL = p[6], p[7], p[8], p[9]
    f, k1, tau_x, tau_scale = p[10], p[11], p[12], p[13]
    V, n, h, xx, c = x[0], x[1], x[2], x[3], x[4]
    Vs = _VS_SLOPE * V + _VS_SHIFT  # errata 7: Vs = (127 V + 8265) / 105
    # errata 7: alpha_m = 0.1 (50 - Vs) / (exp((50 - Vs)/10) - 1) = u / expm1(u), u = (50-Vs)/10
    am = _xexpm1((50.0 - Vs) / 10.0)[0]
    bm = 4.0 * vmath.exp((25.0 - Vs) / 18.0)
    # errata 7: alpha_n = 0.01 (55 - Vs) / (exp((55 - Vs)/10) - 1) = 0.1 u / expm1(u)
    an = 0.1 * _xexpm1((55.0 - Vs) / 10.0)[0]
    bn = 0.125 * vmath.exp((45.0 - Vs) / 80.0)
    ah = 0.07 * vmath.exp((25.0 - Vs) / 20.0)
    bh = 1.0 / (vmath.exp((55.0 - Vs) / 10.0) + 1.0)
    minf = am / (am + bm)
    xinf = 1.0 / (vmath.exp(-0.15 * (V + 50.0)) + 1.0)  # errata 4: x_inf of V, not Vs
    m3 = minf * minf * minf
    n2 = n * n
    # errata 5: the paper's "k_KCa" is gKCa
    dx[0] = (
        -gNa * m3 * h * (V - VNa)
        - gCa * xx * (V - VCa)  # errata 8: keep the paper's x-current with VCa = 140
        - (gK * n2 * n2 + gKCa * c / (0.5 + c)) * (V - VK)
        - gL * (V - VL)  # errata 2-3: VL = -40 (printed as a second "VCa"), gL = 0.003
    ) / C
    # errata 1: the paper swaps n and h; errata 6: tau_w = 12.5 / (alpha_w + beta_w)
    dx[1] = (an * (1.0 - n) - bn * n) / tau_scale
    dx[2] = (ah * (1.0 - h) - bh * h) / tau_scale
    dx[3] = (xinf - xx) / tau_x  # errata 4: tau_x = 235 ms, omitted in the paper
    dx[4] = f * (k1 * xx * (VCa - V) - c)


@njit(cache=True)
def plant_jac(x, p, J):
    C, gNa, gCa, gK, gL, gKCa = p[0], p[1], p[2], p[3], p[4], p[5]
    VNa, VCa, VK = p[6], p[7], p[8]  # VL = p[9] does not enter J
    f, k1, tau_x, tau_scale = p[10], p[11], p[12], p[13]
    V, n, h, xx, c = x[0], x[1], x[2], x[3], x[4]
    Vs = _VS_SLOPE * V + _VS_SHIFT
    # rates and their derivatives with respect to Vs
    bu, dbu = _xexpm1((50.0 - Vs) / 10.0)
    am = bu
    dam = -0.1 * dbu
    bm = 4.0 * vmath.exp((25.0 - Vs) / 18.0)
    dbm = -bm / 18.0
    bu, dbu = _xexpm1((55.0 - Vs) / 10.0)
    an = 0.1 * bu
    dan = -0.01 * dbu
    bn = 0.125 * vmath.exp((45.0 - Vs) / 80.0)
    dbn = -bn / 80.0
    ah = 0.07 * vmath.exp((25.0 - Vs) / 20.0)
    dah = -ah / 20.0
    bh = 1.0 / (vmath.exp((55.0 - Vs) / 10.0) + 1.0)
    dbh = 0.1 * bh * (1.0 - bh)
    sm = am + bm
    minf = am / sm
    dminf = (dam * bm - am * dbm) / (sm * sm) * _VS_SLOPE  # d m_inf / dV
    xinf = 1.0 / (vmath.exp(-0.15 * (V + 50.0)) + 1.0)
    dxinf = 0.15 * xinf * (1.0 - xinf)
    m2 = minf * minf
    m3 = m2 * minf
    n3 = n * n * n
    gKtot = gK * n3 * n + gKCa * c / (0.5 + c)
    J[0, 0] = (-gNa * h * (3.0 * m2 * dminf * (V - VNa) + m3) - gCa * xx - gKtot - gL) / C
    J[0, 1] = -4.0 * gK * n3 * (V - VK) / C
    J[0, 2] = -gNa * m3 * (V - VNa) / C
    J[0, 3] = -gCa * (V - VCa) / C
    J[0, 4] = -gKCa * 0.5 / ((0.5 + c) * (0.5 + c)) * (V - VK) / C
    J[1, 0] = (dan * (1.0 - n) - dbn * n) * _VS_SLOPE / tau_scale
    J[1, 1] = -(an + bn) / tau_scale
    J[1, 2] = 0.0
    J[1, 3] = 0.0
    J[1, 4] = 0.0
    J[2, 0] = (dah * (1.0 - h) - dbh * h) * _VS_SLOPE / tau_scale
    J[2, 1] = 0.0
    J[2, 2] = -(ah + bh) / tau_scale
    J[2, 3] = 0.0
    J[2, 4] = 0.0
    J[3, 0] = dxinf / tau_x
    J[3, 1] = 0.0
    J[3, 2] = 0.0
    J[3, 3] = -1.0 / tau_x
    J[3, 4] = 0.0
    J[4, 0] = -f * k1 * xx
    J[4, 1] = 0.0
    J[4, 2] = 0.0
    J[4, 3] = f * k1 * (VCa - V)
    J[4, 4] = -f


register(
    Model(
        name="plant",
        kind="ode",
        title="Plant, parabolic bursting (corrected)",
        summary=(
            "C V' = -gNa m_inf^3 h (V-VNa) - gCa x (V-VCa) - (gK n^4 + gKCa c/(0.5+c))(V-VK) "
            "- gL (V-VL),  w' = (w_inf(V) - w)/tau_w(V) for w = n, h (HH rates at "
            "Vs = (127 V + 8265)/105, tau_w = 12.5/(alpha_w + beta_w)),  "
            "x' = (x_inf(V) - x)/tau_x,  c' = f (k1 x (VCa - V) - c)   "
            "(paper Appendix B.4, read as its figures need: n/h unswapped, VL = -40, "
            "gL = 0.003, "
            "tau_x = 235)"
        ),
        variables=("V", "n", "h", "x", "c"),
        parameters={
            "C": 1.0,
            "gNa": 4.0,
            "gCa": 0.004,
            "gK": 0.3,
            "gL": 0.003,  # errata 3: the paper prints 0.004
            "gKCa": 0.03,  # errata 5: printed as k_KCa in the V equation
            "VNa": 30.0,
            "VCa": 140.0,
            "VK": -75.0,
            "VL": -40.0,  # errata 2: printed as a second "VCa = -40"
            "f": 0.0003,
            "k1": 0.0085,
            "tau_x": 235.0,  # errata 4: omitted in the paper
            "tau_scale": 12.5,  # errata 6: tau_w = 12.5 / (alpha_w + beta_w)
        },
        module=__name__,
        rhs_name="plant_rhs",
        jac_name="plant_jac",
        observable="h",
        omega0_paper=OMEGA0["plant"],
        horizon=30000.0,
        rtol=1e-6,
        atol=1e-300,
        window="last_period",
        reference=ReferenceCycle(
            REFERENCE["omega0:plant"].value,
            10791.821774,
            (-37.761858, 0.12622210, 0.47644017, 0.72489987, 0.60939708),
            _ERRATA,
        ),
        domain_radius=1e4,
    )
)
