"""Planar and chaotic-transient ODEs: Van der Pol (Fig. 1a) and Lorenz at r = 320 (Sec. III.A)."""

from __future__ import annotations

from numba import njit

from ..paper import OMEGA0, REFERENCE
from .base import Model, ReferenceCycle
from .registry import register

# Accurate cycle values: DOP853 at rtol 1e-11 with Poincaré-section root finding, computed for
# this project (team errata sheet, "Reference cycle values"); the paper prints 6 digits.
_ERRATA = "DOP853 rtol 1e-11, Poincaré section (project errata sheet)"


@njit(cache=True)
def vdp_rhs(x, p, dx):
    mu = p[0]
    dx[0] = x[1]
    dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0]


@njit(cache=True)
def vdp_jac(x, p, J):
    mu = p[0]
    J[0, 0] = 0.0
    J[0, 1] = 1.0
    J[1, 0] = -2.0 * mu * x[0] * x[1] - 1.0
    J[1, 1] = mu * (1.0 - x[0] * x[0])


register(
    Model(
        name="vdp",
        kind="ode",
        title="Van der Pol",
        summary="x' = y,  y' = mu (1 - x^2) y - x   (paper Fig. 1(a), mu = 1)",
        variables=("x", "y"),
        parameters={"mu": 1.0},
        module=__name__,
        rhs_name="vdp_rhs",
        jac_name="vdp_jac",
        observable="y",
        omega0_paper=OMEGA0["vdp"],
        horizon=100.0,
        rtol=1e-6,
        atol=1e-50,
        reference=ReferenceCycle(REFERENCE["omega0:vdp"].value, 6.6632868593, (0.0, 2.1727137),
                                 _ERRATA),
    )
)


@njit(cache=True)
def lorenz_rhs(x, p, dx):
    sigma, r, b = p[0], p[1], p[2]
    dx[0] = sigma * (x[1] - x[0])
    dx[1] = x[0] * (r - x[2]) - x[1]
    dx[2] = x[0] * x[1] - b * x[2]


@njit(cache=True)
def lorenz_jac(x, p, J):
    sigma, r, b = p[0], p[1], p[2]
    J[0, 0] = -sigma
    J[0, 1] = sigma
    J[0, 2] = 0.0
    J[1, 0] = r - x[2]
    J[1, 1] = -1.0
    J[1, 2] = -x[0]
    J[2, 0] = x[1]
    J[2, 1] = x[0]
    J[2, 2] = -b


register(
    Model(
        name="lorenz",
        kind="ode",
        title="Lorenz (r = 320)",
        summary=(
            "x' = sigma (y - x),  y' = x (r - z) - y,  z' = x y - b z   "
            "(paper eq. (Lorenz), Sec. III.A; stable cycle with transient chaos at r = 320)"
        ),
        variables=("x", "y", "z"),
        parameters={"sigma": 10.0, "r": 320.0, "b": 8.0 / 3.0},
        module=__name__,
        rhs_name="lorenz_rhs",
        jac_name="lorenz_jac",
        observable="x",
        omega0_paper=OMEGA0["lorenz"],
        horizon=50.0,
        rtol=1e-9,
        atol=1e-300,
        reference=ReferenceCycle(
            REFERENCE["omega0:lorenz"].value, 0.40655666544, (0.0, 38.113753, 270.79826), _ERRATA
        ),
    )
)


@njit(cache=True)
def radial_clock_rhs(x, p, dx):
    omega = p[0]
    s = 1.0 - (x[0] * x[0] + x[1] * x[1])
    dx[0] = x[0] * s - omega * x[1]
    dx[1] = x[1] * s + omega * x[0]


@njit(cache=True)
def radial_clock_jac(x, p, J):
    omega = p[0]
    s = 1.0 - (x[0] * x[0] + x[1] * x[1])
    J[0, 0] = s - 2.0 * x[0] * x[0]
    J[0, 1] = -2.0 * x[0] * x[1] - omega
    J[1, 0] = -2.0 * x[0] * x[1] + omega
    J[1, 1] = s - 2.0 * x[1] * x[1]


register(
    Model(
        name="radial_clock",
        kind="ode",
        title="Radial isochron clock",
        summary=(
            "r' = r (1 - r^2), theta' = omega in Cartesian form; closed-form asymptotic phase "
            "Theta(x, y) = atan2(y, x) for g = x (isochrons are rays; a test case, not in the "
            "paper)"
        ),
        variables=("x", "y"),
        parameters={"omega": 1.0},
        module=__name__,
        rhs_name="radial_clock_rhs",
        jac_name="radial_clock_jac",
        observable="x",
        omega0_paper=1.0,
        horizon=40.0,
        rtol=1e-10,
        window="last_period",
        reference=ReferenceCycle(1.0, 2.0 * 3.141592653589793, (1.0, 0.0),
                                 "exact: the unit circle with angular speed omega"),
    )
)


@njit(cache=True)
def linear_rhs(x, p, dx):
    dx[0] = p[0] * x[0] + p[1] * x[1]
    dx[1] = p[2] * x[0] + p[3] * x[1]


@njit(cache=True)
def linear_jac(x, p, J):
    J[0, 0] = p[0]
    J[0, 1] = p[1]
    J[1, 0] = p[2]
    J[1, 1] = p[3]


register(
    Model(
        name="linear",
        kind="ode",
        title="Linear system (test)",
        summary=(
            "x' = a x + b y,  y' = c x + d y: FTLEs known in closed form, "
            "log sigma_max(expm(A T)) / T (a test case without a limit cycle)"
        ),
        variables=("x", "y"),
        parameters={"a": -1.0, "b": 2.0, "c": 0.0, "d": 0.5},
        module=__name__,
        rhs_name="linear_rhs",
        jac_name="linear_jac",
        observable="x",
        omega0_paper=1.0,
        horizon=10.0,
        rtol=1e-10,
        reference=None,
    )
)
