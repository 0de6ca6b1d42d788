"""Closed forms the phase reduction is checked against: the independent references of the
report's rows beyond the paper (Section R), each a function of the model's parameters.

The Stuart–Landau oscillator ż = (μ + iω) z − (1 + ib)|z|² z, z = x + iy, in polar form
ṙ = r(μ − r²), φ̇ = ω − b r², has the stable cycle r = √μ and (Mauroy, Mezić & Moehlis,
Physica D 261 (2013), Sec. 4.1, and by direct substitution):

- ω0 = ω − bμ;
- the Floquet exponents 0 and −2μ (the multiplier e^{−2μ T0});
- the asymptotic phase Θ = arg z − b ln(r/√μ), so Z = ∇Θ = (−y − bx, x − by)/r²;
- the slowest isostable coordinate ψ = c (1 − μ/r²), with ψ(φ(t, x)) = e^{−2μt} ψ(x).  With the
  tool's normalisation (w · v = 1 for the unit slow Floquet vector v, w the left one)
  c = √(1 + b²)/2 at μ = 1; the rows compare the shape, with c fitted, and state c.
"""

from __future__ import annotations

import math

import numpy as np


def stuart_landau_parameters(parameters: dict) -> tuple[float, float, float]:
    """(μ, ω, b) from a config's ``model.parameters`` (names mu, w, b)."""
    return float(parameters["mu"]), float(parameters["w"]), float(parameters["b"])


def stuart_landau_omega0(mu: float, w: float, b: float) -> float:
    """ω0 = ω − bμ."""
    return w - b * mu


def stuart_landau_floquet_exponent(mu: float) -> float:
    """The non-trivial Floquet exponent −2μ."""
    return -2.0 * mu


def stuart_landau_iprc(states: np.ndarray, b: float) -> np.ndarray:
    """Z = ∇Θ = (−y − bx, x − by)/r² at each row (x, y) of ``states``."""
    x, y = np.asarray(states, dtype=float).T[:2]
    r2 = x * x + y * y
    return np.column_stack([(-y - b * x) / r2, (x - b * y) / r2])


def stuart_landau_isostable_shape(x: np.ndarray, y: np.ndarray, mu: float) -> np.ndarray:
    """1 − μ/r² (ψ up to its constant factor) on the grid x × y (NaN at the origin)."""
    r2 = np.asarray(x, dtype=float)[:, None] ** 2 + np.asarray(y, dtype=float)[None, :] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        shape = 1.0 - mu / r2
    return np.where(r2 > 0.0, shape, math.nan)
