"""Floquet multipliers of a limit cycle: the eigenvalues of its monodromy matrix.

For x' = F(x) with a T0-periodic orbit γ, the monodromy matrix is M(T0), the solution of
M' = J(γ(t)) M, M(0) = I over one period.  Its eigenvalues μ_k are the Floquet multipliers and
λ_k = log(μ_k) / T0 the Floquet exponents.  One multiplier is 1 (the direction F(γ(0)) along
the cycle, M(T0) F(γ(0)) = F(γ(T0)) = F(γ(0))); its distance from 1 measures how accurately
M(T0) was computed.  The cycle is orbitally stable when every other |μ_k| < 1; the slowest
decaying one gives the isostable coordinate's eigenvalue (Mauroy, Mezić & Moehlis 2013).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model


@dataclass(frozen=True)
class Floquet:
    """``multipliers`` (n,) complex: the trivial one first, then by decreasing modulus;
    ``exponents`` (n,) complex, log(μ)/T0 (principal branch); ``trivial_error`` = |μ_0 − 1|;
    ``monodromy`` (n, n) M(T0)."""

    multipliers: np.ndarray
    exponents: np.ndarray
    trivial_error: float
    monodromy: np.ndarray

    @property
    def stable(self) -> bool:
        """Every non-trivial multiplier inside the unit circle."""
        return bool(np.all(np.abs(self.multipliers[1:]) < 1.0))


class FloquetFailed(RuntimeError):
    """The variational integration along the cycle did not finish."""


def monodromy(model: Model, params, point, period: float, integrator: Integrator) -> np.ndarray:
    """M(T0) from ``point`` on the cycle (the variational system of the FTLE kernel)."""
    res = api.ftle(model, np.asarray(point, dtype=np.float64)[None, :], params,
                   horizon=float(period), integrator=integrator, lanes=1, matrix=True)
    if res.status[0] != 0:
        raise FloquetFailed(f"the variational integration along the cycle failed "
                            f"({api.STATUS_NAMES[int(res.status[0])]})")
    return res.matrix[0]


def real_eigenvector(matrix: np.ndarray, value: float) -> tuple[np.ndarray, float]:
    """(v, |μ − value|): the eigenvector of ``matrix`` for its eigenvalue μ nearest ``value``,
    turned real (its largest component's phase removed).  Of ``matrix.T``: the left one."""
    mu, vec = np.linalg.eig(np.asarray(matrix, dtype=float))
    k = int(np.argmin(np.abs(mu - value)))
    v = vec[:, k]
    v = v * np.exp(-1j * portable.angle(v[np.argmax(np.abs(v))]))
    return np.real(v), float(abs(mu[k] - value))


def floquet_of(matrix: np.ndarray, period: float) -> Floquet:
    """Multipliers and exponents of the monodromy matrix ``matrix`` of a cycle of ``period``."""
    mu = np.linalg.eigvals(matrix).astype(np.complex128)
    trivial = int(np.argmin(np.abs(mu - 1.0)))
    rest = np.delete(mu, trivial)
    rest = rest[np.argsort(-np.abs(rest), kind="stable")]
    mu = np.concatenate([[mu[trivial]], rest])
    with np.errstate(divide="ignore"):
        exponents = (portable.log(np.abs(mu)) + 1j * portable.angle(mu)) / period
    return Floquet(mu, exponents, float(abs(mu[0] - 1.0)), matrix)


def floquet(model: Model, params, point, period: float, integrator: Integrator) -> Floquet:
    """The Floquet multipliers of the cycle through ``point`` with period ``period``."""
    return floquet_of(monodromy(model, params, point, period, integrator), period)
