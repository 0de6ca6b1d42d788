"""β at infinite horizon: extrapolation of β(T), and how many phases are still moving.

A horizon study gives β(T_k) ± σ_k.  The finite-T phase Θ_T differs from Θ where trajectories
have not yet reached the cycle (slow passages, long transients), and β(T) approaches its limit
as a power of T:

    β(T) = β∞ − c T^(−p)                                                     (1)

fitted by weighted nonlinear least squares (scipy.optimize.curve_fit, σ_k absolute).

The error of β∞ includes the model's: with 4–6 horizons the exponent p is poorly determined
and β∞ moves with it, so the stated interval is the **profile-likelihood** interval, the union
over every p with χ²(p) ≤ χ²_min + 1 (p on a grid in [p_min, p_max], (β∞, c) refitted at
each p) of β∞(p) ± σ_stat(p).  A curvature error at the best p alone would ignore that the
data barely tell p = 0.5 from p = 2; a "spread between p = 0.5 and p = 1" would depend on two
arbitrary choices.  β∞ at p fixed to 0.5 and 1 is reported beside it for comparison.

The β(T) of a horizon study share their sample points, so their errors are positively
correlated: (1) fitted as if independent gives a χ² that is too small (the interval is then
wider than it need be, i.e. conservative for a trend that every point shares).

Once no phase moves any more (the still-moving fraction below is 0), β(T) is constant and the
last horizon's β is the converged value; a transient that dies out faster than a power law
(exponentially) makes (1) extrapolate above it, so β∞ is then an upper reading.

Still moving: the fraction of sample points whose phase changes by more than ``tol`` between
two horizons (or over one more period), geodesically on the circle.  Pure numpy / scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import portable
from .phase import geodesic_distance


@dataclass
class Extrapolation:
    """β∞ of (1) with its profile-likelihood interval."""

    beta_inf: float  # at the best p
    stderr: float  # half-width of the profile interval (statistical + model)
    interval: tuple[float, float]
    p: float  # best exponent
    p_range: tuple[float, float]  # exponents with χ² ≤ χ²_min + 1
    c: float
    chi2: float
    dof: int
    stat_stderr: float  # at the best p only
    fixed_p: dict = field(default_factory=dict)  # {p: (β∞, σ)} for p = 0.5, 1

    def curve(self, T) -> np.ndarray:
        return self.beta_inf - self.c * np.asarray(T, dtype=float) ** (-self.p)

    def as_dict(self) -> dict:
        return {"beta_inf": self.beta_inf, "stderr": self.stderr,
                "interval": list(self.interval), "p": self.p, "p_range": list(self.p_range),
                "c": self.c, "chi2": self.chi2, "dof": self.dof,
                "stat_stderr": self.stat_stderr,
                "fixed_p": {str(k): list(v) for k, v in self.fixed_p.items()}}


def _fit_fixed_p(T, b, s, p):
    """Weighted linear least squares of (1) at fixed p: (β∞, c, cov, χ²)."""
    u = -portable.power(T, -p)
    w = 1.0 / s ** 2
    c, beta_inf, _ = portable.line_fit(u, b, weights=w)
    # (β∞, c) covariance (AᵀWA)⁻¹ of the design A = [1, u], in closed form
    sw, su, suu = portable.fsum(w), portable.fsum(w * u), portable.fsum(w * u * u)
    det = sw * suu - su * su
    cov = np.array([[suu, -su], [-su, sw]]) / det
    chi2 = portable.fsum(((beta_inf + c * u - b) / s) ** 2)
    return beta_inf, c, cov, chi2


def extrapolate_beta(T, beta, stderr, *, p_bounds=(0.1, 4.0), n_grid=391) -> Extrapolation:
    """Fit (1) to β(T) ± σ and return β∞ with its profile-likelihood interval (module doc).

    Needs at least three finite values with positive errors; the best p comes from
    ``curve_fit`` started at the best grid point (bounded to ``p_bounds``)."""
    from scipy.optimize import curve_fit

    T = np.asarray(T, dtype=float)
    b = np.asarray(beta, dtype=float)
    s = np.asarray(stderr, dtype=float)
    ok = np.isfinite(T) & np.isfinite(b) & np.isfinite(s) & (s > 0) & (T > 0)
    T, b, s = T[ok], b[ok], s[ok]
    if len(T) < 3:
        raise ValueError("extrapolating beta(T) needs at least three horizons with errors")
    # Scale T so T^(-p) stays O(1) for every p of the grid.
    t0 = float(portable.exp(np.mean(portable.log(T))))
    x = T / t0
    grid = np.linspace(p_bounds[0], p_bounds[1], n_grid)
    fits = [_fit_fixed_p(x, b, s, p) for p in grid]
    chi = np.array([f[3] for f in fits])
    k = int(np.argmin(chi))
    p_best, chi_best = float(grid[k]), float(chi[k])
    if 0 < k < n_grid - 1:
        try:
            popt, _ = curve_fit(lambda xx, bi, c, p: bi - c * xx ** (-p), x, b,
                                p0=(fits[k][0], fits[k][1], p_best), sigma=s,
                                absolute_sigma=True,
                                bounds=([-np.inf, -np.inf, p_bounds[0]],
                                        [np.inf, np.inf, p_bounds[1]]))
            f = _fit_fixed_p(x, b, s, float(popt[2]))
            if f[3] <= chi_best:
                p_best, chi_best = float(popt[2]), f[3]
        except (RuntimeError, ValueError):  # keep the grid optimum
            pass
    bi, c, cov, chi_best = _fit_fixed_p(x, b, s, p_best)
    inside = chi <= chi_best + 1.0
    lo = min(bi - math.sqrt(cov[0, 0]),
             min(f[0] - math.sqrt(f[2][0, 0]) for f, keep in zip(fits, inside) if keep))
    hi = max(bi + math.sqrt(cov[0, 0]),
             max(f[0] + math.sqrt(f[2][0, 0]) for f, keep in zip(fits, inside) if keep))
    fixed = {}
    for p in (0.5, 1.0):
        fb, _, fcov, _ = _fit_fixed_p(x, b, s, p)
        fixed[p] = (fb, math.sqrt(fcov[0, 0]))
    p_in = grid[inside]
    return Extrapolation(bi, 0.5 * (hi - lo), (lo, hi), p_best,
                         (float(p_in.min()), float(p_in.max())) if len(p_in) else (p_best,
                                                                                     p_best),
                         c * t0 ** p_best, chi_best, len(T) - 3, math.sqrt(cov[0, 0]), fixed)


def moving_fraction(before: np.ndarray, after: np.ndarray, tol: float) -> float:
    """Fraction of the points (finite in both) whose phase moves by more than ``tol`` rad
    (geodesic distance on the circle) from ``before`` to ``after``."""
    before = np.asarray(before, dtype=float)
    after = np.asarray(after, dtype=float)
    ok = np.isfinite(before) & np.isfinite(after)
    if not ok.any():
        return math.nan
    return float(np.mean(geodesic_distance(before[ok], after[ok]) > tol))


def moving_fractions(phases, tol: float) -> np.ndarray:
    """For phases at successive horizons (list of (n,) arrays), the fraction still moving by
    more than ``tol`` from each horizon to the next: (len − 1,), the value at T_k reading
    "not yet settled at T_k"."""
    return np.array([moving_fraction(a, b, tol) for a, b in zip(phases[:-1], phases[1:])])
