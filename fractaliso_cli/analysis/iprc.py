"""The infinitesimal phase response curve Z(θ) = ∇Θ(x^γ(θ)) on the cycle, two independent ways.

(a) Adjoint: Z solves Z' = −J(γ(t))ᵀ Z, T0-periodic, with Z · F(γ(t)) = ω0.  Z(0) is the left
eigenvector of the monodromy matrix M(T0) for the trivial multiplier 1; going backward,
Z(t_k)ᵀ = Z(t_{k+1})ᵀ Φ(t_{k+1}, t_k), with Φ(t_{k+1}, t_k) the fundamental matrix from γ(t_k)
over Δt = T0/N (all N in one batch).  Backward, the adjoint's non-trivial Floquet components
shrink, so errors die out; Z · F = ω0 is restored at each step and the largest correction
|ω0 / (Z · F) − 1| is the method's accuracy figure.

(b) Gradient of the Fourier average: Θ = arg A with A(x) = (1/L) ∫_window g(φ(t, x)) e^{−iω0 t} dt,
so ∇Θ = Im(∇A / A); for g = x_j, ∂A/∂x_k is the Fourier average of Φ_{jk}(t), a state
component of the variational system, and for an expression g that of Σ_j ∂g/∂x_j Φ_jk
(:mod:`.variational`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model
from ..models.observable import Observable
from .cycle import CycleNotFound, CycleResult
from .floquet import FloquetFailed, at_rows, monodromy, real_eigenvector
from .phase import PhaseProblem
from .prc import finite_prc
from .variational import gradient_observable, variational_model


def vector_field(model: Model, params, states) -> np.ndarray:
    """F(x) at each row of ``states`` (m, n) -> (m, n)."""
    return at_rows(model.compiled()[0], params, states, (model.dim,))


@dataclass
class AdjointPrc:
    """Z by the adjoint method: ``z`` (N, n) at the given cycle points; ``correction`` the
    largest |ω0 / (Z · F) − 1| removed over the N backward steps; ``closure`` |Z(t_0) − Z(0)| /
    |Z(0)|, Z(t_0) found after one backward period from the eigenvector Z(0);
    ``trivial_error`` |μ − 1| of the multiplier used; ``monodromy`` M(T0) (n, n);
    ``propagators`` (N, n, n) Φ(t_{k+1}, t_k) from each cycle point over T0/N (None when read
    back from a file)."""

    z: np.ndarray
    correction: float
    closure: float
    trivial_error: float
    monodromy: np.ndarray
    propagators: np.ndarray | None = None


def adjoint_prc(model: Model, params, states: np.ndarray, period: float,
                integrator: Integrator, lanes="auto") -> AdjointPrc:
    """Z at the N cycle points ``states`` (N, n), which must follow each other along the cycle
    by Δt = ``period`` / N (states[k + 1] = φ(Δt, states[k]), states[0] after the last).
    Raises CycleNotFound if a variational integration fails."""
    states = np.ascontiguousarray(states, dtype=np.float64)
    n_pts, n = states.shape
    omega0 = 2.0 * math.pi / period
    try:
        m = monodromy(model, params, states[0], period, integrator)
    except FloquetFailed as exc:
        raise CycleNotFound(str(exc)) from None
    props = api.ftle(model, states, params, horizon=period / n_pts, integrator=integrator,
                     lanes=lanes, matrix=True)
    if np.any(props.status != 0):
        raise CycleNotFound("the variational integration along the cycle failed ("
                            f"{api.failures(props.status)})")
    f = vector_field(model, params, states)
    z0, trivial = real_eigenvector(m.T, 1.0)  # wᵀ M = μ wᵀ for μ nearest 1
    z0 = z0 * (omega0 / math.fsum(z0 * f[0]))
    out = np.empty_like(states)
    z, worst = z0, 0.0
    for k in range(n_pts - 1, -1, -1):
        z = portable.matvec(props.matrix[k].T, z)
        c = omega0 / math.fsum(z * f[k])
        worst = max(worst, abs(c - 1.0))
        z = z * c
        out[k] = z
    closure = portable.norm(out[0] - z0) / portable.norm(z0)
    return AdjointPrc(out, worst, closure, trivial, m, props.matrix)


@dataclass
class GradientPrc:
    """Z = Im(∇A / A) by the variational system: ``z`` (N, n) (NaN where it failed),
    ``average`` A (N,) complex, ``status`` (N,) the status of each point's integration (0:
    finished)."""

    z: np.ndarray
    average: np.ndarray
    status: np.ndarray


def gradient_prc(model: Model, params, states: np.ndarray, *, omega: float,
                 observable: Observable | int, t_end: float, t_window: float,
                 integrator: Integrator, lanes="auto", state_control: bool = True
                 ) -> GradientPrc:
    """∇Θ at each row of ``states`` (N, n) for g = ``observable`` (an int: that state
    variable): n + 1 Fourier averages of the variational system over [t_window, t_end] (A,
    then ∂A/∂x_k), accumulated in one integration (:func:`.variational.gradient_observable`);
    ``state_control`` as :func:`.variational.variational_model`'s."""
    states = np.ascontiguousarray(states, dtype=np.float64)
    n_pts, n = states.shape
    if not isinstance(observable, Observable):
        observable = Observable(text=model.variables[int(observable)], index=int(observable))
    aug = variational_model(model, state_control)
    y0 = np.hstack([states, np.tile(np.eye(n).ravel(), (n_pts, 1))])
    res = api.ode_fourier_averages(aug, y0, params, omega=omega,
                                   observable=gradient_observable(model, observable),
                                   t_end=t_end, t_window=t_window, integrator=integrator,
                                   radius=math.inf, lanes=lanes)
    status = res.status
    averages = res.average.T
    a = averages[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.column_stack([np.imag(d / a) for d in averages[1:]])
    z[(status != 0) | ~np.isfinite(z).all(axis=1)] = np.nan
    return GradientPrc(z, a, status)


@dataclass
class FiniteApproach:
    """The finite PRC Z_e(θ)/|e| = (Θ(x^γ(θ) + e) − Θ(x^γ(θ)))/|e| against Z(θ) · ê (the
    adjoint's) at each amplitude |e|: ``amplitudes`` (k,), ``direction`` ê (n,) and its
    ``label``, ``scaled`` (k, N) Z_e/|e|, ``errors`` (k,) max over θ of |Z_e/|e| − Z · ê|,
    ``order`` the slope of ln(error) against ln|e| (1: the O(|e|) approach)."""

    amplitudes: np.ndarray
    direction: np.ndarray
    label: str
    scaled: np.ndarray
    errors: np.ndarray
    order: float


def finite_approach(amplitudes, direction: np.ndarray, label: str, perturbed: np.ndarray,
                    reference: np.ndarray, z: np.ndarray) -> FiniteApproach:
    """:class:`FiniteApproach` from the phases ``perturbed`` (k, N) of x^γ(θ) + |e| ê, those
    of the cycle points ``reference`` (N,) and the infinitesimal PRC ``z`` (N, n)."""
    amplitudes = np.asarray(amplitudes, dtype=float)
    scaled = finite_prc(perturbed, reference[None, :]) / amplitudes[:, None]
    exact = portable.matvec(z, direction)
    dev = np.abs(scaled - exact[None, :])
    errors = np.array([np.max(d[np.isfinite(d)]) if np.isfinite(d).any() else math.nan
                       for d in dev])
    return FiniteApproach(amplitudes, direction, label, scaled, errors,
                          portable.log_slope(portable.log(amplitudes), errors))


@dataclass
class IprcResult:
    """Z(θ) on the cycle by both methods: ``theta`` (N,), ``states`` (N, n) the cycle points,
    ``adjoint`` and ``gradient`` their results; ``seconds`` the wall time of each method;
    ``warnings`` what the summary says beside them; ``transient`` |μ_2|^(t_window / T0), what
    is left of the slowest non-trivial Floquet mode at the window's start (the gradient's
    relative error is of this order); ``finite`` the finite PRC's approach to Z · ê (with
    ``prc.direction``)."""

    problem: PhaseProblem
    omega0_source: str
    cycle: CycleResult
    theta: np.ndarray
    states: np.ndarray
    adjoint: AdjointPrc
    gradient: GradientPrc
    warnings: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)
    transient: float = math.nan
    finite: FiniteApproach | None = None

    @property
    def difference(self) -> np.ndarray:
        """|Z_adjoint − Z_gradient| (N, n)."""
        return np.abs(self.adjoint.z - self.gradient.z)

    @property
    def max_difference(self) -> float:
        """max |Z_adjoint − Z_gradient| over θ and components (the points where (b) failed
        left out; NaN if it failed everywhere)."""
        d = self.difference
        return float(np.max(d[np.isfinite(d)])) if np.any(np.isfinite(d)) else math.nan
