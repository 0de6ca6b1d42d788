"""Floquet multipliers of a limit cycle: the eigenvalues of its monodromy matrix.

For x' = F(x) with a T0-periodic orbit γ, the monodromy matrix is M(T0), the solution of
M' = J(γ(t)) M, M(0) = I over one period.  Its eigenvalues μ_k are the Floquet multipliers and
λ_k = log(μ_k) / T0 the Floquet exponents.  One multiplier is 1 (the direction F(γ(0)) along
the cycle, M(T0) F(γ(0)) = F(γ(T0)) = F(γ(0))); its distance from 1 measures how accurately
M(T0) was computed.  The cycle is orbitally stable when every other |μ_k| < 1; the slowest
decaying one gives the isostable coordinate's eigenvalue (Mauroy, Mezić & Moehlis 2013).

A map's invariant circle with an irrational rotation number has no period and no monodromy
matrix.  Its multipliers per iteration are e^{λ_k}, with λ_k the Lyapunov exponents of the
Jacobian cocycle J(x_t) along an orbit on the circle (Benettin's QR: J(x_t) Q_t = Q_{t+1} R_t,
λ_k = ⟨log |R_t,kk|⟩).  Along the circle the average is the weighted Birkhoff one, which
converges faster than any power of the orbit's length on a quasi-periodic circle (Das, Sander &
Yorke 2017).  The tangent exponent is 0 on the circle, so its multiplier's distance from 1 is
the accuracy figure, as for a cycle.  QR gives moduli: in two dimensions the normal
multiplier's sign is that of det J when it keeps one sign along the orbit (the tangent one is
positive on a circle whose map preserves its orientation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model


@dataclass(frozen=True)
class Floquet:
    """``multipliers`` (n,) complex: the trivial one first, then by decreasing modulus;
    ``exponents`` (n,) complex, log(μ)/T0 (principal branch; a map's: per iteration);
    ``trivial_error`` = |μ_0 − 1|; ``monodromy`` (n, n) M(T0) (None for a map's circle)."""

    multipliers: np.ndarray
    exponents: np.ndarray
    trivial_error: float
    monodromy: np.ndarray | None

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


def at_rows(function, params, states, shape: tuple[int, ...]) -> np.ndarray:
    """``function(x, p, out)`` (a model's compiled rhs or jac) at each row of ``states``
    (m, n) -> (m, *shape)."""
    p = np.ascontiguousarray(params, dtype=np.float64)
    states = np.ascontiguousarray(states, dtype=np.float64)
    out = np.zeros((len(states), *shape))
    for k in range(len(states)):
        function(states[k], p, out[k])
    return out


def jacobians(model: Model, params, states) -> np.ndarray:
    """J(x) at each row of ``states`` (m, n) -> (m, n, n)."""
    return at_rows(model.compiled()[1], params, states, (model.dim, model.dim))


def birkhoff_weights(n: int) -> np.ndarray:
    """w(s) = exp(-1/(s(1-s))) at s = t/n, t = 0..n-1, summing to 1: the weighted Birkhoff
    average of an orbit of a quasi-periodic circle converges faster than any power of 1/n
    (Das, Sander & Yorke 2017; the kernels' rotation number uses the same weight)."""
    s = np.arange(n) / n
    with np.errstate(divide="ignore"):
        w = np.where(s > 0.0, np.exp(-1.0 / (s * (1.0 - s))), 0.0)
    return w / w.sum()


def lyapunov_logs(jacs: np.ndarray) -> np.ndarray:
    """log |R_t,kk| (m, n) of Benettin's QR along the Jacobian cocycle ``jacs`` (m, n, n):
    J_t Q_t = Q_{t+1} R_t with Q_0 = I."""
    q = np.eye(jacs.shape[1])
    logs = np.empty(jacs.shape[:2])
    for t, jac in enumerate(jacs):
        q, r = np.linalg.qr(jac @ q)
        logs[t] = portable.log(np.abs(np.diag(r)))
    return logs


def circle_floquet(model: Model, params, orbit: np.ndarray) -> Floquet:
    """The multipliers per iteration of a map's invariant circle from an ``orbit`` (m, n) on
    it: e^{λ_k} with λ_k the weighted Birkhoff averages of Benettin's log |R_kk|, the trivial
    (tangent) one first.  ``monodromy`` is None."""
    jacs = jacobians(model, params, orbit)
    weights = birkhoff_weights(len(orbit))
    exponents = weights @ lyapunov_logs(jacs)
    trivial = int(np.argmin(np.abs(exponents)))
    rest = np.delete(exponents, trivial)
    rest = rest[np.argsort(-rest, kind="stable")]
    exponents = np.concatenate([[exponents[trivial]], rest]).astype(np.complex128)
    multipliers = portable.exp(exponents.real).astype(np.complex128)
    if model.dim == 2:
        det = np.linalg.det(jacs)
        if np.all(det < 0.0):
            multipliers[1] = -multipliers[1]
            exponents[1] += 1j * np.pi
    return Floquet(multipliers, exponents, abs(math.expm1(exponents[0].real)), None)
