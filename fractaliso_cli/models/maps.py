"""Discrete-time maps with an attracting invariant circle (Sec. II.B, III.B)."""

from __future__ import annotations

import math

from numba import njit

from ..paper import OMEGA0, REFERENCE
from .base import Model, ReferenceCycle
from .registry import register

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def mezic_rhs(x, p, dx):
    a, gamma = p[0], p[1]
    s = math.sin(_TWO_PI * x[1])
    dx[0] = (1.0 - gamma) * x[0] + a * s * s
    dx[1] = x[0] + x[1] + a * s


@njit(cache=True)
def mezic_jac(x, p, J):
    a, gamma = p[0], p[1]
    s = math.sin(_TWO_PI * x[1])
    c = math.cos(_TWO_PI * x[1])
    J[0, 0] = 1.0 - gamma
    J[0, 1] = 2.0 * a * s * c * _TWO_PI
    J[1, 0] = 1.0
    J[1, 1] = 1.0 + a * _TWO_PI * c


register(
    Model(
        name="mezic_map",
        kind="map",
        title="Discrete map of Sec. III.B",
        summary=(
            "x' = (1 - gamma) x + a sin^2(2 pi y),  y' = x + y + a sin(2 pi y) mod 1   "
            "(paper Sec. III.B; only y is reduced mod 1, as the paper's figures need)"
        ),
        variables=("x", "y"),
        parameters={"a": 0.03, "gamma": 0.06123456756432},
        module=__name__,
        rhs_name="mezic_rhs",
        jac_name="mezic_jac",
        observable="y",
        # The paper's printed nu0 is off in the 8th digit; the accurate rotation number is
        # paper.REFERENCE["nu0:mezic_map"] (project errata sheet, item 13).
        omega0_paper=OMEGA0["mezic_map"],
        horizon=5000,
        moduli={"y": 1.0},
        reference=ReferenceCycle(
            _TWO_PI * REFERENCE["nu0:mezic_map"].value,
            1.0 / REFERENCE["nu0:mezic_map"].value,
            (0.23959415, 0.69870337),
            "rotation number by long orbit averaging (project errata sheet, item 13)",
        ),
    )
)


@njit(cache=True)
def linear_circle_rhs(x, p, dx):
    nu0, gamma = p[0], p[1]
    dx[0] = gamma * (x[0] - nu0) + nu0
    dx[1] = x[1] + x[0]


@njit(cache=True)
def linear_circle_jac(x, p, J):
    gamma = p[1]
    J[0, 0] = gamma
    J[0, 1] = 0.0
    J[1, 0] = 1.0
    J[1, 1] = 1.0


register(
    Model(
        name="fig1b_map",
        kind="map",
        title="Map of Fig. 1(b)",
        summary=(
            "x' = gamma (x - nu0) + nu0 mod 1,  y' = y + x mod 1   "
            "(paper Fig. 1(b), after Mezic & Banaszuk; attractor x = nu0)"
        ),
        variables=("x", "y"),
        parameters={"nu0": 0.5613245623, "gamma": 0.06123456756432},
        module=__name__,
        rhs_name="linear_circle_rhs",
        jac_name="linear_circle_jac",
        observable="y",
        omega0_paper=OMEGA0["fig1b_map"],
        horizon=5000,
        moduli={"x": 1.0, "y": 1.0},
        reference=ReferenceCycle(
            _TWO_PI * REFERENCE["nu0:fig1b_map"].value,
            1.0 / REFERENCE["nu0:fig1b_map"].value,
            (0.5613245623, 0.0),
            "exact: the attractor is x = nu0, on which y rotates by nu0 (errata item 14)",
        ),
    )
)
