"""The slowest isostable coordinate ψ of a stable limit cycle (Mauroy, Mezić & Moehlis 2013;
Wilson & Moehlis 2016): the Koopman eigenfunction ψ(φ(t, x)) = e^{λt} ψ(x) of the slowest
decaying Floquet exponent λ < 0 (multiplier μ = e^{λ T0}, real, 0 < μ < 1).

Near the cycle, ψ(y) = P(y) + O(P²) with the projection P(y) = w(Θ(y)) · (y − γ(Θ(y))): γ(θ)
is the cycle point of phase θ and w(θ) the periodic left Floquet vector of μ, w' = −Jᵀ w + λ w.
So ψ(x) = lim_{t→∞} ψ_t(x), ψ_t = e^{−λt} P(φ(t, x)), where the phase of φ(t, x) is
Θ(x) + ω0 t.  At a finite t, ψ_t = ψ (1 + b(θ_t) P_t + O(P_t²)) with P_t = P(φ(t, x)) ≈ ψ e^{λt}
the distance left, while the integration error ε is amplified to ε / |P_t| (relative).  Two
times a whole number k of periods apart share θ_t, so one Richardson step removes the b term:
with r = e^{λ k T0} = μ^k,

    ψ ≈ (ψ_{t+kT0} − r ψ_t) / (1 − r),   relative error O(P_t²) + O(ε / (r P_t)),

balanced where |P_t| = (ε / r)^{1/3} (an error of about ε^{2/3} r^{−1/3}), k the fewest
periods with μ^k ≤ :data:`SEPARATION`.  Each point is followed in sub-steps of k T0 / M (M
the fewest with r^{1/M} ≥ :data:`SUB_RATIO`) until |P_t| falls to that distance, and k T0
further: points far from the cycle (large ψ) are taken later than near ones, each within a
factor r^{1/M} of its balance.  (The Laplace average (1/T) ∫ e^{−λt} P(φ(t, x)) dt has the
same limit and the same amplified error.)  Errors of Θ enter only at second order, since
w · F = 0 on the cycle.

w at the N cycle points t_k = k T0/N: w(t_N) = w(0) is the left eigenvector of M(T0) for μ,
and going backward w(t_k) = μ^{−1/N} Φ(t_{k+1}, t_k)ᵀ w(t_{k+1}).  Backward, the components of
faster modes shrink, but the trivial one grows by 1/μ over a period: it is removed at each
step, w ← w − (w · F / ω0) Z with Z the infinitesimal PRC (Z · F = ω0).  Scale: w(0) · v(0) = 1
for the unit right eigenvector v(0) at the first cycle point, so that ψ(x_c + s v(0)) ≈ s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import portable
from .floquet import Floquet, real_eigenvector

REAL_TOL = 1e-9
"""A multiplier with |Im μ| above this times |μ| is complex (no real isostable coordinate)."""
CHUNK = 2048
"""Phases evaluated at once by :class:`PeriodicInterpolant` (memory: CHUNK × N/2 complex)."""


class NoIsostable(ValueError):
    """The cycle has no real, slowest decaying non-trivial Floquet multiplier 0 < μ < 1."""


@dataclass(frozen=True)
class SlowMode:
    """The slowest non-trivial Floquet mode: ``multiplier`` μ, ``exponent`` λ = log(μ)/T0,
    ``right`` v(0) (unit, its largest component positive) and ``left`` w(0) (w · v = 1) at
    the cycle point of the monodromy matrix."""

    multiplier: float
    exponent: float
    right: np.ndarray
    left: np.ndarray


def slow_mode(floquet: Floquet, period: float) -> SlowMode:
    """The mode of the slowest non-trivial multiplier of ``floquet``; NoIsostable when it is
    complex, not positive, or not inside the unit circle."""
    mu = floquet.multipliers
    if len(mu) < 2:
        raise NoIsostable("a one-dimensional system has no isostable coordinate")
    slow = complex(mu[1])
    if abs(slow.imag) > REAL_TOL * abs(slow):
        raise NoIsostable(f"the slowest non-trivial Floquet multipliers are a complex pair "
                          f"({slow.real:.6g} ± {abs(slow.imag):.6g}i): the slowest isostable "
                          "coordinate is complex")
    if not 0.0 < slow.real < 1.0:
        raise NoIsostable(f"the slowest non-trivial Floquet multiplier is {slow.real:.6g}: an "
                          "isostable coordinate needs a real multiplier 0 < mu < 1 (a stable "
                          "cycle, not flipping sides each period)")
    m = floquet.monodromy
    right, left = real_eigenvector(m, slow.real)[0], real_eigenvector(m.T, slow.real)[0]
    right, pairing = scale_of(right, left)
    return SlowMode(slow.real, portable.log(slow.real) / period, right, left / pairing)


def scale_of(right: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, float]:
    """(v, w · v): the slow vector ``right`` made a unit vector with its largest component
    positive, and the pairing that ``left`` is divided by so that w · v = 1."""
    right = right / portable.norm(right)
    right = right if right[np.argmax(np.abs(right))] > 0 else -right
    return right, math.fsum(left * right)


def left_floquet_vectors(mode: SlowMode, propagators: np.ndarray, field: np.ndarray,
                         prc: np.ndarray, omega0: float) -> tuple[np.ndarray, float]:
    """w(t_k) at the N cycle points (the module docstring's backward recursion): (w (N, n),
    closure |w(t_0) − w(0)| / |w(0)| after one period).  ``propagators`` (N, n, n)
    Φ(t_{k+1}, t_k), ``field`` (N, n) F and ``prc`` (N, n) Z at the points."""
    n_pts = len(propagators)
    shrink = mode.multiplier ** (-1.0 / n_pts)
    out = np.empty((n_pts, len(mode.left)))
    w = mode.left
    for k in range(n_pts - 1, -1, -1):
        w = shrink * portable.matvec(propagators[k].T, w)
        w = w - (math.fsum(w * field[k]) / omega0) * prc[k]
        out[k] = w
    return out, portable.norm(out[0] - mode.left) / portable.norm(mode.left)


class PeriodicInterpolant:
    """The trigonometric interpolant of values (N, m) at the phases θ_k = 2πk/N."""

    def __init__(self, values: np.ndarray):
        values = np.asarray(values, dtype=float)
        n_pts = len(values)
        weights = np.full(n_pts // 2 + 1, 2.0)
        weights[0] = 1.0
        if n_pts % 2 == 0:
            weights[-1] = 1.0
        self.coefficients = np.fft.rfft(values, axis=0) * (weights / n_pts)[:, None]

    def __call__(self, theta) -> np.ndarray:
        """The interpolated values (len(theta), m) at the phases ``theta``."""
        theta = np.asarray(theta, dtype=float)
        orders = np.arange(len(self.coefficients))
        out = np.empty((len(theta), self.coefficients.shape[1]))
        for s in range(0, len(theta), CHUNK):
            waves = np.exp(1j * np.outer(theta[s:s + CHUNK], orders))
            out[s:s + CHUNK] = np.real(waves @ self.coefficients)
        return out


def interpolation_error(values: np.ndarray) -> float:
    """max |interpolant of the even-indexed values − the odd-indexed ones| / max |values|: how
    well the N points resolve the curve (a bound: the interpolant uses all N)."""
    values = np.asarray(values, dtype=float)
    n_pts = len(values) - len(values) % 2
    half = PeriodicInterpolant(values[:n_pts:2])
    theta = 2.0 * math.pi * np.arange(1, n_pts, 2) / n_pts
    scale = float(np.max(np.abs(values))) or 1.0
    return float(np.max(np.abs(half(theta) - values[1:n_pts:2]))) / scale


SEPARATION = 0.5
"""The two samples of a point are the fewest whole periods apart with μ^k at most this."""
SUB_RATIO = 0.5
"""Each sub-step shrinks |P| by at least this factor's worth (r^{1/M} ≥ SUB_RATIO)."""
MAX_SUBSTEPS = 2000
"""A point not at the extrapolation distance after this many sub-steps is taken there."""


@dataclass(frozen=True)
class Ladder:
    """How each point is followed: sub-steps of ``step`` / ``substeps``, until |P| ≤
    ``distance``, then ``step`` = k T0 further (``ratio`` r = μ^k over it).  ``shared_phase``:
    the two samples have the same phase (a cycle's whole periods), so the Richardson step
    removes the first-order bias; a map's circle has no period, its samples' phases differ by
    k ω0, and the bias stays of first order (its distance is chosen for that)."""

    step: float
    substeps: int
    ratio: float
    distance: float
    shared_phase: bool = True


def ladder(mode: SlowMode, period: float, error: float,
           distance: float | None = None) -> Ladder:
    """The :class:`Ladder` of a cycle: k the fewest periods with μ^k ≤ :data:`SEPARATION`,
    M sub-steps of k T0 each shrinking |P| by no more than :data:`SUB_RATIO`; the distance
    ``distance``, or (error / r)^{1/3}, where the Richardson step's remaining bias and the
    amplified integration error ``error`` are of one size (module docstring)."""
    k = max(1, math.ceil(portable.log(SEPARATION) / portable.log(mode.multiplier)))
    ratio = mode.multiplier ** k
    substeps = max(1, math.ceil(portable.log(ratio) / portable.log(SUB_RATIO)))
    if distance is None:
        distance = portable.exp((portable.log(error) - portable.log(ratio)) / 3.0)
    return Ladder(k * period, substeps, ratio, float(distance))


def richardson(early: np.ndarray, late: np.ndarray, ratio: float) -> np.ndarray:
    """(ψ_{t+kT0} − r ψ_t) / (1 − r): the b ψ P term removed."""
    return (late - ratio * early) / (1.0 - ratio)


def projection(states: np.ndarray, theta: np.ndarray, cycle_and_left: PeriodicInterpolant,
               n: int) -> tuple[np.ndarray, np.ndarray]:
    """(P = w(θ) · (y − γ(θ)), |w(θ)|) for the states ``states`` (m, n) of phases ``theta``
    (m,); ``cycle_and_left`` interpolates [γ, w] (2n columns)."""
    gw = cycle_and_left(theta)
    gamma, w = gw[:, :n], gw[:, n:]
    return np.sum(w * (states - gamma), axis=1), np.sqrt(np.sum(w * w, axis=1))


class CycleProjector:
    """P = w(θ) · (y − γ(θ)) near a cycle (:func:`projection`), ``cycle_and_left``
    interpolating [γ, w]."""

    def __init__(self, cycle_and_left: PeriodicInterpolant, n: int):
        self.cycle_and_left, self.n = cycle_and_left, n

    def project(self, states: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return projection(states, theta, self.cycle_and_left, self.n)


def wrapped_difference(x: np.ndarray, y: np.ndarray, moduli: np.ndarray) -> np.ndarray:
    """x − y with each variable of modulus M > 0 taken into [−M/2, M/2)."""
    d = x - y
    m = np.where(moduli > 0.0, moduli, 1.0)
    return np.where(moduli > 0.0, d - m * np.floor(d / m + 0.5), d)
