"""The slowest isostable coordinate of a two-dimensional map's invariant circle.

A circle of irrational rotation number has no period, so there is no monodromy matrix whose
left eigenvector starts w(θ) as for a cycle (:mod:`.isostable`).  Instead, on a circle
x = γ(θ) with T(γ(θ)) = γ(θ + ω0), ψ(T(x)) = μ ψ(x) and ψ ≈ w(Θ(x)) · (x − γ(Θ(x))) near it
need the covector field w(θ) with

    w(θ + ω0) J(γ(θ)) = μ w(θ),   w(θ) · γ'(θ) = 0.

In two dimensions w(θ) = s(θ) n(θ), n(θ) = (−γ'_2, γ'_1)(θ) normal to the circle.  Since
n(θ + ω0) J(γ(θ)) annihilates γ'(θ) (J γ'(θ) is parallel to γ'(θ + ω0)), it equals a(θ) n(θ)
for a scalar a(θ), and s solves the cohomological equation

    σ(θ + ω0) − σ(θ) = log μ − log a(θ),   s = e^σ,

term by term in Fourier: σ_m (e^{imω0} − 1) = −(log a)_m for m ≠ 0, solvable for a
Diophantine ν0; its m = 0 term says log μ = ⟨log a⟩, the normal Lyapunov exponent, which is
checked against the circle's multiplier (:func:`.floquet.circle_floquet`).

γ(θ) itself is a Fourier series fitted to an orbit on the circle, θ_t = θ_c + t ω0: the
weighted Birkhoff averages of x_t e^{−imθ_t} (super-polynomial convergence, Das, Sander &
Yorke 2017) say how many modes stand above their noise, and least squares over the orbit
fits those; a variable taken modulo M that winds around the circle is lifted first (γ_k(θ) =
periodic part + winding θ / 2π).

Scale as for a cycle: w(θ_c) · v(θ_c) = 1 for the unit slow vector v at the orbit's first
point, v found by iterating J⁻¹ backward along the circle (the tangent direction falls
behind by μ per iteration).  The isochron of γ(θ) is tangent to v(θ) there, which gives the
phase of a point near the circle more accurately than a map's Fourier average (its error
O(1/N) would enter ψ at first order, through w'(θ)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import portable
from .floquet import birkhoff_weights, jacobians
from .isostable import wrapped_difference

TWO_PI = 2.0 * math.pi
MAX_MODES = 512
"""Fourier modes of γ(θ) at most."""
MODE_TOL = 1e-15
"""The noise floor of γ's coefficients is at least this (relative to the circle's size)."""
DRIFT_PASSES = 2
"""Fits of the circle's series, each with the phases' drift the last one found removed."""
FLOOR_FACTOR = 10.0
FLOOR_WINDOW = 8
EXTRA_MODES = 8
"""γ's series keeps the modes before the first one below FLOOR_FACTOR times the noise floor
(the lowest maximum of FLOOR_WINDOW successive averages), and EXTRA_MODES more, which the
least-squares fit determines well.  Far beyond, the averages are noise, and some are aliases:
a mode m with (m − k) ν0 near an integer looks like mode k along an orbit of N points, so a
large error there fits the orbit and not the circle between its points."""
BACKWARD_DIGITS = 40.0
"""The slow vector v: backward iterations until the tangent component fell by e^-this."""
NEWTON_STEPS = 3
PHASE_STEP = 0.1
"""A point's phase is corrected by Newton's method (this many steps) where the correction is
below this (rad); farther from the circle its Fourier-average phase is kept."""


class NoCircleIsostable(ValueError):
    """The circle has no slowest isostable coordinate this method can compute (says why)."""


@dataclass(frozen=True)
class CircleCurve:
    """γ(θ) = Re Σ_m c_m e^{imθ} + winding θ/2π, reduced modulo ``moduli`` (0: none)."""

    coefficients: np.ndarray  # (modes + 1, n) complex; c_0 real
    winding: np.ndarray  # (n,) the lift's slope (a multiple of the modulus), 0 for a plain one
    moduli: np.ndarray  # (n,)
    omega_base: float  # the phase advance per iteration is omega_base + omega_fine, the fine
    omega_fine: float = 0.0  # part below the resolution of a double (10^4 ulps: 1e-11 rad)

    @property
    def omega(self) -> float:
        """The phase advance per iteration (to a double)."""
        return self.omega_base + self.omega_fine

    def orbit_phases(self, theta_c: float, count: int) -> np.ndarray:
        """The phases of an orbit of ``count`` iterates from the phase θ_c (exactly as fitted:
        :func:`orbit_phases`)."""
        return orbit_phases(theta_c, self.omega_base, count, self.omega_fine)

    def _series(self, theta, derivative: bool) -> np.ndarray:
        theta = np.asarray(theta, dtype=float)
        orders = np.arange(len(self.coefficients))
        waves = np.exp(1j * np.outer(theta, orders))
        c = self.coefficients * (1j * orders)[:, None] if derivative else self.coefficients
        return np.real(waves @ c)

    def lifted(self, theta) -> np.ndarray:
        """γ(θ) without the modulo reduction (len(theta), n)."""
        return self._series(theta, False) + np.outer(np.asarray(theta) / TWO_PI, self.winding)

    def __call__(self, theta) -> np.ndarray:
        """γ(θ) (len(theta), n), each wound variable reduced into [0, modulus)."""
        return reduce(self.lifted(theta), self.moduli)

    def tangent(self, theta) -> np.ndarray:
        """γ'(θ) (len(theta), n)."""
        return self._series(theta, True) + self.winding / TWO_PI


def reduce(x: np.ndarray, moduli: np.ndarray) -> np.ndarray:
    """x with each variable of modulus M > 0 reduced into [0, M)."""
    m = np.where(moduli > 0.0, moduli, 1.0)
    return np.where(moduli > 0.0, x - m * np.floor(x / m), x)


def circle_curve(orbit: np.ndarray, theta_c: float, omega0: float,
                 moduli: np.ndarray) -> CircleCurve:
    """γ(θ) from an ``orbit`` (N, n) on the circle whose point t has the phase
    θ_c + t ω0 (module docstring); the curve's ``omega`` is ω0 refined from the orbit.

    ω0 is known to about 1e-13, which over N iterates drifts the phases: each pass counts the
    modes above the averages' noise, then fits them and the correction δ of ω0 together by
    least squares (Gauss–Newton: x_t ≈ γ(θ_t) + t δ γ'(θ_t))."""
    orbit = np.asarray(orbit, dtype=float)
    moduli = np.asarray(moduli, dtype=float)
    steps = np.arange(len(orbit), dtype=float)
    phases = orbit_phases(theta_c, omega0, len(orbit))
    winding = np.zeros(orbit.shape[1])
    for k, modulus in enumerate(moduli):
        if modulus > 0.0:
            winding[k] = _winding(orbit[:, k], phases, float(modulus))
    fine, tangent = 0.0, None
    for _ in range(DRIFT_PASSES):
        phases = orbit_phases(theta_c, omega0, len(orbit), fine)
        periodic = _periodic_part(orbit, phases, winding, moduli)
        keep = _modes_above_noise(periodic, phases, circle_size(orbit))
        design = _design(phases, keep)
        if tangent is None:
            first = np.linalg.lstsq(design, periodic, rcond=None)[0]
            tangent = CircleCurve(_coefficients(first, keep), winding, moduli,
                                  omega0).tangent(phases)
        n, width = orbit.shape[1], design.shape[1]
        joint = np.zeros((len(steps) * n, width * n + 1))
        for k in range(n):
            joint[k::n, k * width:(k + 1) * width] = design
            joint[k::n, -1] = steps / len(steps) * tangent[:, k]  # scaled: well conditioned
        solution = np.linalg.lstsq(joint, periodic.ravel(), rcond=None)[0]
        fine += float(solution[-1]) / len(steps)
        curve = CircleCurve(_coefficients(solution[:-1].reshape(n, width).T, keep), winding,
                            moduli, omega0, fine)
        tangent = curve.tangent(orbit_phases(theta_c, omega0, len(orbit), fine))
    return curve


def orbit_phases(theta_c: float, omega: float, count: int, fine: float = 0.0) -> np.ndarray:
    """θ_c + t (ω + fine) for t = 0..count−1, reduced into [θ_c, θ_c + 2π) without the
    rounding of t ω (1e-11 rad at t = 2·10^4): the turns t ν split as t ν_hi (exact) +
    t (ν − ν_hi + fine/2π); ``fine`` a correction below the resolution of ω."""
    nu = omega / TWO_PI
    nu_hi = math.floor(nu * 2.0**26) / 2.0**26
    t = np.arange(count, dtype=float)
    turns = np.mod(t * nu_hi, 1.0) + t * ((nu - nu_hi) + fine / TWO_PI)
    return theta_c + TWO_PI * np.mod(turns, 1.0)


def _winding(values: np.ndarray, phases: np.ndarray, modulus: float) -> float:
    """The lift's slope W of a wound variable among 0 and ±modulus: the one that leaves the
    smallest periodic part of values − W θ/2π."""
    spreads = {}
    for wind in (0.0, modulus, -modulus):
        part = values - wind * phases / TWO_PI
        spreads[wind] = float(np.ptp(part[0] + wrapped_difference(part, part[0],
                                                                  np.array(modulus))))
    return min(spreads, key=spreads.get)


def _periodic_part(orbit: np.ndarray, phases: np.ndarray, winding: np.ndarray,
                   moduli: np.ndarray) -> np.ndarray:
    """x_t − W θ_t/2π, each wound variable taken continuous (near its first value)."""
    part = orbit - np.outer(phases / TWO_PI, winding)
    return np.where(moduli > 0.0, part[0] + wrapped_difference(part, part[0], moduli), part)


def _modes_above_noise(periodic: np.ndarray, phases: np.ndarray, scale: float) -> int:
    """How many modes of the series stand above the noise of their weighted Birkhoff
    averages (:data:`FLOOR_FACTOR`)."""
    weights = birkhoff_weights(len(phases))
    size = np.array([np.max(np.abs((weights * np.exp(-1j * m * phases)) @ periodic))
                     for m in range(MAX_MODES + 1)])
    window = np.array([np.max(size[m:m + FLOOR_WINDOW])
                       for m in range(1, len(size) - FLOOR_WINDOW)])
    floor = max(float(np.min(window)), MODE_TOL * scale)
    below = np.flatnonzero(size[1:] < FLOOR_FACTOR * floor)
    found = int(below[0]) + 1 if len(below) else len(size)
    return min(found + EXTRA_MODES, MAX_MODES)


def _design(phases: np.ndarray, modes: int) -> np.ndarray:
    """Columns 1, cos mθ, sin mθ (m = 1..modes−1) at the phases: the truncated series."""
    angles = np.outer(phases, np.arange(1, modes))
    return np.hstack([np.ones((len(phases), 1)), np.cos(angles), np.sin(angles)])


def _coefficients(solution: np.ndarray, modes: int) -> np.ndarray:
    """The complex c_m (modes, n) of the least-squares solution over :func:`_design`."""
    out = np.zeros((modes, solution.shape[1]), dtype=np.complex128)
    out[0] = solution[0]
    out[1:] = solution[1:modes] - 1j * solution[modes:]
    return out


def fit_residual(curve: CircleCurve, orbit: np.ndarray, theta_c: float) -> float:
    """max |γ(θ_c + t ω) − x_t| over the orbit, relative to the circle's size: how well the
    series represents the circle."""
    phases = curve.orbit_phases(theta_c, len(orbit))
    d = wrapped_difference(curve(phases), orbit, curve.moduli)
    return float(np.max(np.abs(d))) / circle_size(orbit)


def circle_size(orbit: np.ndarray) -> float:
    """The largest range of a variable over the orbit (a wound one: its modulus at most)."""
    return float(np.max(np.ptp(orbit, axis=0))) or 1.0


@dataclass(frozen=True)
class CircleLeft:
    """w(θ) = s(θ) n(θ) at the uniform phases ``theta``: ``left`` (N, n), ``log_mu`` ⟨log a⟩
    (the normal exponent the cohomological equation implies)."""

    theta: np.ndarray
    left: np.ndarray
    log_mu: float


def normal_left_field(model, params, curve: CircleCurve, omega0: float,
                      n_points: int) -> CircleLeft:
    """w(θ) at θ_j = 2πj/N, up to a constant factor (module docstring)."""
    require_plane(model)
    theta = TWO_PI * np.arange(n_points) / n_points
    normal = _normal(curve.tangent(theta))
    ahead = _normal(curve.tangent(theta + omega0))
    jac = jacobians(model, params, curve(theta))
    pulled = np.einsum("ti,tij->tj", ahead, jac)
    a = np.sum(pulled * normal, axis=1) / np.sum(normal * normal, axis=1)
    if not np.all(a > 0.0):
        raise NoCircleIsostable("the circle's normal direction flips under the map (the "
                                "normal factor a(θ) is not positive everywhere): an isostable "
                                "coordinate needs a multiplier 0 < mu < 1")
    log_a = portable.log(a)
    spectrum = np.fft.rfft(log_a) / n_points
    orders = np.arange(len(spectrum))
    divisors = np.exp(1j * orders * omega0) - 1.0
    sigma_hat = np.zeros_like(spectrum)
    sigma_hat[1:] = -spectrum[1:] / divisors[1:]
    if n_points % 2 == 0:
        sigma_hat[-1] = sigma_hat[-1].real  # the Nyquist term stays real
    sigma = np.fft.irfft(sigma_hat * n_points, n=n_points)
    s = portable.exp(sigma - float(np.max(sigma)))
    return CircleLeft(theta, s[:, None] * normal, float(spectrum[0].real))


def require_plane(model) -> None:
    """NoCircleIsostable unless ``model`` has two variables (the method's normal n(θ))."""
    if model.dim != 2:
        raise NoCircleIsostable(f"the isostable coordinate of an invariant circle is computed "
                                f"for two-dimensional maps; '{model.name}' has {model.dim} "
                                "variables")


def _normal(tangent: np.ndarray) -> np.ndarray:
    return np.column_stack([-tangent[:, 1], tangent[:, 0]])


def slow_vectors(model, params, curve: CircleCurve, theta: np.ndarray, omega0: float,
                 multiplier: float) -> np.ndarray:
    """The unit slow vectors v(θ) (len(theta), 2) of the circle (each with its normal
    component along n(θ) positive): J⁻¹ iterated backward from θ + K ω0 to θ, K enough for
    the tangent part to fall by e^-BACKWARD_DIGITS (it falls by μ per iteration)."""
    theta = np.asarray(theta, dtype=float)
    steps = max(1, math.ceil(BACKWARD_DIGITS / max(-portable.log(abs(multiplier)), 1e-3)))
    v = _normal(curve.tangent(theta + omega0 * steps))
    for k in range(steps - 1, -1, -1):
        jac = jacobians(model, params, curve(theta + omega0 * k))
        v = np.linalg.solve(jac, v[:, :, None])[:, :, 0]
        v = v / np.sqrt(np.sum(v * v, axis=1))[:, None]
    side = np.sign(np.sum(v * _normal(curve.tangent(theta)), axis=1))
    return v * side[:, None]


class CircleProjector:
    """P = w(θ) · (x − γ(θ)) near a map's circle, as the isostable run projects: γ from the
    circle's series, w and the slow vectors v from trigonometric interpolants; θ is first
    corrected to the phase of the point's isochron, which at γ(θ) is tangent to v(θ), so
    that a phase error of the grid's Fourier averages (O(1/N) for a map) does not enter P."""

    def __init__(self, curve: CircleCurve, left, right):
        self.curve, self.left, self.right = curve, left, right

    def phase_near(self, states: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """θ with x − γ(θ) along v(θ), by Newton's method from ``theta`` (kept where it
        would move by more than PHASE_STEP: far from the circle)."""
        theta = np.asarray(theta, dtype=float)
        out = theta.copy()
        for _ in range(NEWTON_STEPS):
            v = self.right(out)
            u = np.column_stack([-v[:, 1], v[:, 0]])
            d = wrapped_difference(states, self.curve(out), self.curve.moduli)
            step = np.sum(u * d, axis=1) / np.sum(u * self.curve.tangent(out), axis=1)
            out = out + step
        return np.where(np.abs(out - theta) < PHASE_STEP, out, theta)

    def project(self, states: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, |w|) at the corrected phases."""
        theta = self.phase_near(states, theta)
        w = self.left(theta)
        d = wrapped_difference(states, self.curve(theta), self.curve.moduli)
        return np.sum(w * d, axis=1), np.sqrt(np.sum(w * w, axis=1))
