"""The phase sensitivity coefficient β = 1 − α and its evidence (Sec. IV, Appendix C).

Two-point approximation of the phase sensitivity function (Appendix C):
    f̃(x_k, ε) = max_{x' ∈ {x_k − εe, x_k + εe}} d(Θ(x_k), Θ(x'))
with d the geodesic distance on the circle (eq. geo_dist).  Estimators:

(i)  ⟨f⟩(ε) ~ ε^α on A ∩ B (eq. phase_uncert_coeff): α is the slope of ln⟨f⟩ against ln ε;
(ii) μ(M_δθ(ε)) ~ ε^(N − D) (eq. sensitivity): the fraction of sample points whose phase moves
     by more than δθ, whose slope gives α by the second method.

The slope is fitted over the longest run of ε on which the local slope stays constant within a
tolerance (a linear-region detector, as in FractalDimensions.jl), or over the run that reaches
the smallest ε (α is the limit ε → 0 of eq. phase_uncert_coeff), with a bootstrap error over
the sample points.  Pure numpy: arrays in, small dataclasses out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import portable
from .phase import geodesic_distance
from .tails import MIN_EFFECTIVE_POINTS, TailDiagnostics, tail_diagnostics

MIN_FIT_POINTS = 3  # fewer ε values than this in the scaling range cannot give a slope
SHORT_RANGE_DECADES = 1.5  # a scaling range shorter than this is flagged as untrustworthy


def two_point_sensitivity(center: np.ndarray, minus: np.ndarray, plus: np.ndarray) -> np.ndarray:
    """f̃ of Appendix C.

    center : (n,) Θ(x_k);  minus, plus : (n, m) Θ(x_k ∓ ε_j e).  Returns (n, m); a neighbour
    outside the basin (NaN) is ignored, and f̃ is NaN where the centre or both are NaN.
    """
    d_minus = geodesic_distance(center[:, None], minus)
    d_plus = geodesic_distance(center[:, None], plus)
    both = np.stack([d_minus, d_plus])
    out = np.full(d_minus.shape, np.nan)
    ok = ~np.all(np.isnan(both), axis=0)
    out[ok] = np.nanmax(both[:, ok], axis=0)
    return out


def mean_sensitivity(f: np.ndarray) -> np.ndarray:
    """⟨f⟩ over the valid sample points, per ε: (n, m) -> (m,)."""
    valid = np.isfinite(f)
    counts = valid.sum(axis=0)
    sums = np.where(valid, f, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def fraction_above(f: np.ndarray, delta_theta: float) -> np.ndarray:
    """μ(M_δθ(ε)) / μ(A ∩ B): the fraction of valid points with f̃ > δθ, per ε."""
    valid = np.isfinite(f)
    counts = valid.sum(axis=0)
    above = (np.where(valid, f, 0.0) > delta_theta).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, above / np.maximum(counts, 1), np.nan)


def local_slopes(eps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """d ln(values) / d ln ε between successive ε, (m,) -> (m - 1,); NaN where not positive."""
    with np.errstate(invalid="ignore", divide="ignore"):
        lv = portable.log(np.where(values > 0, values, np.nan))
    return np.diff(lv) / np.diff(portable.log(eps))


FLOOR_RATIO = 4.0  # ⟨f⟩ within this factor over >= 3 ε at the small-ε end, rising with...
FLOOR_RISE = 0.6  # ...a local slope above this further on, marks an integration-noise floor
FLOOR_MARGIN = 3.0  # points with ⟨f⟩ below this multiple of the floor are left out of fits


def noise_floor(eps: np.ndarray, values: np.ndarray) -> float:
    """The level of a plateau of ⟨f⟩ at small ε caused by integration error, or 0.

    Phase errors of the integrator make ⟨f⟩ level off at small ε (it wanders within a small
    factor, whatever ε) and then rise with slope near 1.  Fractal scaling bends the other way
    (the local slope decreases towards α as ε → 0, or stays constant), so a plateau followed
    by a steeper rise is read as noise: the floor is the median of the plateau.
    """
    k = 0
    lo = hi = values[0]
    for j in range(1, len(values)):
        v = values[j]
        if not (np.isfinite(v) and v > 0):
            break
        lo2, hi2 = min(lo, v), max(hi, v)
        if hi2 > FLOOR_RATIO * lo2:
            break
        lo, hi, k = lo2, hi2, j
    if k < 2 or k >= len(values) - 1:
        return 0.0
    if not np.any(local_slopes(eps[k:], values[k:]) > FLOOR_RISE):
        return 0.0
    return float(np.median(values[:k + 1]))


@dataclass(frozen=True)
class LargestLinearRegion:
    """Choose the longest run of ε over which the local slope stays within ``tol`` of the
    run's median (ties: the run reaching the smallest ε)."""

    tol: float = 0.15

    def find(self, eps: np.ndarray, values: np.ndarray, start: int = 0) -> tuple[int, int]:
        """Indices [i, j] (inclusive, i >= start) of the fit range in ``eps``."""
        slopes = local_slopes(eps, values)
        best = (start, start)
        for i in range(start, len(slopes)):
            j = flat_run_end(slopes, i, self.tol)
            if j is not None and (j - i > best[1] - best[0] or best == (start, start)):
                best = (i, j)
        return best[0], best[1] + 1


def range_indices(eps: np.ndarray, eps_range) -> tuple[int, int]:
    """Indices [lo, hi] (inclusive) of the ε of ``eps`` (increasing) within ``eps_range``
    = (ε_min, ε_max), with a relative slack of 1e-9 for ε written in decimal."""
    lo = int(np.searchsorted(eps, eps_range[0] * (1 - 1e-9)))
    hi = int(np.searchsorted(eps, eps_range[1] * (1 + 1e-9), side="right") - 1)
    return lo, hi


def flat_run_end(slopes: np.ndarray, i: int, tol: float) -> int | None:
    """The last j with slopes[i..j] finite and within ``tol`` of their median (None if
    slopes[i] itself is not finite)."""
    end = None
    for j in range(i, len(slopes)):
        seg = slopes[i:j + 1]
        if not np.all(np.isfinite(seg)) or np.max(np.abs(seg - np.median(seg))) > tol:
            break
        end = j
    return end


MIN_FLAT_INTERVALS = MIN_FIT_POINTS - 1  # intervals of ε a small-ε region needs


@dataclass(frozen=True)
class SmallestEpsilonRegion:
    """Choose the run of ε reaching the smallest ε over which the local slope stays within
    ``tol`` of the run's median, as long as it goes (α = lim_{ε→0} ln⟨f⟩ / ln ε, Sec. IV.A):
    the first ε (from ``start`` on) that begins a run of at least MIN_FLAT_INTERVALS such
    intervals.  Where no such run exists, the largest linear region."""

    tol: float = 0.15

    def find(self, eps: np.ndarray, values: np.ndarray, start: int = 0) -> tuple[int, int]:
        """Indices [i, j] (inclusive, i >= start) of the fit range in ``eps``."""
        slopes = local_slopes(eps, values)
        for i in range(start, len(slopes)):
            end = flat_run_end(slopes, i, self.tol)
            if end is not None and end - i + 1 >= MIN_FLAT_INTERVALS:
                return i, end + 1
        return LargestLinearRegion(self.tol).find(eps, values, start)


Region = LargestLinearRegion | SmallestEpsilonRegion


@dataclass
class SlopeFit:
    """A power law values ~ ε^slope fitted on eps[lo:hi+1]."""

    slope: float
    intercept: float
    stderr: float  # bootstrap standard error if available, else the regression's
    regression_stderr: float
    lo: int
    hi: int
    eps_range: tuple[float, float]
    decades: float
    warnings: list[str] = field(default_factory=list)


def fit_power_law(eps: np.ndarray, values: np.ndarray, *, lo: int | None = None,
                  hi: int | None = None, region: Region | None = None,
                  floor: float = 0.0, first: int = 0) -> SlopeFit:
    """Least-squares slope of ln(values) against ln(eps) over [lo, hi] or an automatic range
    (from index ``first`` on, and starting above ``FLOOR_MARGIN`` × ``floor``)."""
    eps = np.asarray(eps, dtype=float)
    values = np.asarray(values, dtype=float)
    if lo is None or hi is None:
        above = np.flatnonzero(np.nan_to_num(values) > FLOOR_MARGIN * floor) if floor else [0]
        start = min(max(int(above[0]) if len(above) else len(eps), first), len(eps) - 2)
        lo, hi = (region or LargestLinearRegion()).find(eps, values, start)
    sel = slice(lo, hi + 1)
    x = portable.log(eps[sel])
    with np.errstate(divide="ignore", invalid="ignore"):
        y = portable.log(values[sel])
    ok = np.isfinite(y)
    warnings = []
    if ok.sum() < 2:
        return SlopeFit(np.nan, np.nan, np.nan, np.nan, lo, hi, (eps[lo], eps[hi]), 0.0,
                        ["fewer than two positive values in the fit range: no slope"])
    slope, intercept, se = portable.line_fit(x[ok], y[ok])
    decades = float(portable.log10(eps[hi] / eps[lo]))
    if ok.sum() < MIN_FIT_POINTS:
        warnings.append(f"only {int(ok.sum())} values of epsilon in the fit range")
    if decades < SHORT_RANGE_DECADES:
        warnings.append(f"the scaling range spans only {decades:.2f} decades of epsilon")
    return SlopeFit(slope, intercept, se, se, lo, hi, (float(eps[lo]), float(eps[hi])), decades,
                    warnings)


def bootstrap_slope(f: np.ndarray, eps: np.ndarray, lo: int, hi: int, statistic, n_boot: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Slopes of statistic(f[resampled points]) over [lo, hi] for n_boot resamples of the
    sample points (rows of f)."""
    n = f.shape[0]
    x = portable.log(eps[lo:hi + 1])
    slopes = np.empty(n_boot)
    for b in range(n_boot):
        idx = rng.integers(0, n, n)
        slopes[b] = portable.log_slope(x, statistic(f[idx])[lo:hi + 1])
    return slopes


def _name_the_plateau(fit: SlopeFit, tails: TailDiagnostics, floor: float) -> None:
    """A small-ε plateau carried by a few points is heavy tails (one point within ε of an
    isochron jump keeps ⟨f⟩ at about δθ / n whatever ε) or integration noise concentrated on a
    few points: the warning names both, and how to tell them apart."""
    below = tails.n_effective[:fit.lo]
    if len(below) and np.min(below) < MIN_EFFECTIVE_POINTS:
        fit.warnings = [w for w in fit.warnings if "(integration noise)" not in w]
        fit.warnings.append(
            f"<f> levels off at {floor:.2e} rad at small epsilon, carried by "
            f"{np.min(below):.0f} to {np.max(below):.0f} effective sample points (heavy tails, "
            "or integration noise that a tighter rtol would lower): those epsilon are left out "
            "of the fit; if the level stays when rtol is tightened, more sample points would "
            "extend the scaling range, else a tighter rtol would")


@dataclass
class SensitivityResult:
    """β with its evidence: the ε curve, the fit range, error bars, both estimators."""

    epsilon: np.ndarray  # (m,)
    f: np.ndarray  # (n, m) two-point sensitivity per sample point
    mean_f: np.ndarray  # (m,)
    delta_theta: np.ndarray  # (k,)
    frac_above: np.ndarray  # (k, m)
    fit: SlopeFit  # estimator (i)
    noise_floor: float  # ⟨f⟩ level of the integration-noise plateau left out of the fit (0: none)
    fits_mdelta: list[SlopeFit]  # estimator (ii), one per δθ
    infinitesimal: np.ndarray  # (m - 1,) 1 − d ln⟨f⟩/d ln ε at the geometric mid-points
    eps_mid: np.ndarray  # (m - 1,)
    n_valid: int
    n_total: int
    tails: TailDiagnostics | None = None  # how many points ⟨f⟩ rests on, per ε
    resolvable: float = 0.0  # smallest ε that double precision resolves at the points (0: any)
    # stratified sampling: the standard error of ⟨f⟩ and the effective number of points
    # (Σ w f̃)² / Σ (w f̃)² per ε (None for a uniform sample: see ``tails``)
    mean_f_stderr: np.ndarray | None = None
    n_effective: np.ndarray | None = None
    # the fit over the smallest-ε flat region where an automatic fit range leaves out smaller
    # resolved ε (the local slope is not constant over them), else None
    small_epsilon: SlopeFit | None = None

    @property
    def alpha(self) -> float:
        return self.fit.slope

    @property
    def local_slopes(self) -> np.ndarray:
        """d ln⟨f⟩ / d ln ε per interval of ε, (m - 1,) (1 − ``infinitesimal``)."""
        return local_slopes(self.epsilon, self.mean_f)

    @property
    def beta(self) -> float:
        return 1.0 - self.fit.slope


def estimate_sensitivity(center: np.ndarray, minus: np.ndarray, plus: np.ndarray,
                         eps: np.ndarray, *, delta_theta=(0.5,), fit_range=None,
                         region: Region | None = None, n_boot: int = 200,
                         rng: np.random.Generator | None = None,
                         resolvable: float = 0.0) -> SensitivityResult:
    """Both estimators of Sec. IV from the phases of the sample points and their neighbours.

    ``fit_range`` = (ε_min, ε_max) fixes the scaling range for both estimators; None finds it
    with ``region`` (default the largest linear region), on ⟨f⟩ and on each μ(M_δθ) apart.
    ε below ``resolvable`` (see :func:`resolvable_epsilon`) are kept out of automatic fits; a
    fixed range that includes them gets a warning.  Where the largest linear region leaves
    out smaller resolved ε, ``small_epsilon`` holds the fit over the smallest-ε flat region
    (its bootstrap drawn after every other, so the other numbers do not depend on it).
    """
    eps = np.asarray(eps, dtype=float)
    order = np.argsort(eps)
    eps, minus, plus = eps[order], minus[:, order], plus[:, order]
    f = two_point_sensitivity(center, minus, plus)
    valid_rows = np.isfinite(center)
    f = f[valid_rows]
    mf = mean_sensitivity(f)
    first = int(np.searchsorted(eps, resolvable)) if resolvable > 0 else 0
    floor = noise_floor(eps[first:], mf[first:]) if fit_range is None else 0.0
    fit = first_estimator_fit(eps, mf, fit_range, region, first=first, resolvable=resolvable,
                              floor=floor)
    if fit_range is None:
        if floor:
            fit.warnings.append(f"<f> levels off at {floor:.2e} rad at small epsilon "
                                "(integration noise): those epsilon are left out of the fit; "
                                "tighten rtol to extend the scaling range")
    rng = rng or np.random.default_rng(0)
    if n_boot > 0 and f.shape[0] > 1 and np.isfinite(fit.slope):
        boots = bootstrap_slope(f, eps, fit.lo, fit.hi, mean_sensitivity, n_boot, rng)
        fit.stderr = float(np.nanstd(boots, ddof=1))
    dts = np.atleast_1d(np.asarray(delta_theta, dtype=float))
    frac = np.array([fraction_above(f, d) for d in dts]) if f.size else \
        np.full((len(dts), len(eps)), np.nan)
    fits_m = []
    for k, d in enumerate(dts):
        # M_δθ(ε) is empty at small ε for a smooth Θ; fit where it is not, over its own range.
        if fit_range is not None:
            fm = fit_power_law(eps, frac[k], lo=fit.lo, hi=fit.hi)
        else:
            fm = fit_power_law(eps, frac[k], region=region)
        if n_boot > 0 and f.shape[0] > 1 and np.isfinite(fm.slope):
            boots = bootstrap_slope(f, eps, fm.lo, fm.hi,
                                    lambda ff, d=d: fraction_above(ff, d), n_boot, rng)
            fm.stderr = float(np.nanstd(boots, ddof=1))
        fits_m.append(fm)
    slopes = local_slopes(eps, mf)
    tails = tail_diagnostics(f, eps, dts, fit.lo, fit.hi) if f.shape[0] else None
    if floor and tails is not None:
        _name_the_plateau(fit, tails, floor)
    small = small_epsilon_alternative(eps, mf, fit, region, fit_range, floor=floor, first=first)
    if small is not None and n_boot > 0 and f.shape[0] > 1:
        boots = bootstrap_slope(f, eps, small.lo, small.hi, mean_sensitivity, n_boot, rng)
        small.stderr = float(np.nanstd(boots, ddof=1))
    return SensitivityResult(eps, f, mf, dts, frac, fit, floor, fits_m, 1.0 - slopes,
                             np.sqrt(eps[1:] * eps[:-1]), int(valid_rows.sum()), len(center),
                             tails, float(resolvable), small_epsilon=small)


def first_estimator_fit(eps, values, fit_range, region: Region | None, *, first: int,
                        resolvable: float, floor: float = 0.0) -> SlopeFit:
    """The slope of ln ``values`` against ln ε over the fixed ``fit_range``, else over the
    range ``region`` chooses from the first resolved ε (index ``first``) above a noise
    ``floor``, with a warning where unresolved ε are in the fit or left out of it."""
    if fit_range is not None:
        lo, hi = range_indices(eps, fit_range)
        fit = fit_power_law(eps, values, lo=lo, hi=hi)
        if lo < first:
            fit.warnings.append(unresolved_warning(eps, first, resolvable, "are in the fit"))
    else:
        fit = fit_power_law(eps, values, region=region, floor=floor, first=first)
        if first:
            fit.warnings.append(unresolved_warning(eps, first, resolvable,
                                                   "are left out of the fit"))
    return fit


def small_epsilon_alternative(eps, values, fit: SlopeFit, region: Region | None, fit_range, *,
                              floor: float = 0.0, first: int = 0) -> SlopeFit | None:
    """The fit over the smallest-ε flat region (:class:`SmallestEpsilonRegion` with the
    tolerance of ``region``, from the same first ε), where it starts below ``fit``'s range;
    else None, and None for a given ``fit_range`` or a ``region`` that is already the
    smallest-ε one.  Its stderr is the regression's until a caller bootstraps it."""
    if fit_range is not None or isinstance(region, SmallestEpsilonRegion):
        return None
    tol = region.tol if region is not None else LargestLinearRegion().tol
    small = fit_power_law(eps, values, region=SmallestEpsilonRegion(tol), floor=floor,
                          first=first)
    if small.lo >= fit.lo or not np.isfinite(small.slope):
        return None
    return small


RESOLUTION_ULPS = 1e3
"""A perturbation ε is resolved when it is at least this many ulps of the state."""


def resolvable_epsilon(points: np.ndarray) -> float:
    """The smallest ε that double precision resolves along the paths from ``points``:
    RESOLUTION_ULPS × ulp(max |x_k|) over the given states (the sample points and a point of
    the cycle: a path that contracts onto the cycle is largest at one of them).  Below it the
    rounding of x + ε e, and of every step after, is a sizeable part of ε (the map of
    Sec. III.B on x = 1000: ulp(1000) = 1.1e-13, so ε < 1.1e-10)."""
    finite = np.abs(np.asarray(points, dtype=float))
    finite = finite[np.isfinite(finite)]
    if not finite.size:
        return 0.0
    return float(RESOLUTION_ULPS * np.spacing(np.max(finite)))


def unresolved_warning(eps, first: int, resolvable: float, what: str) -> str:
    return (f"epsilon below {resolvable:.2e} ({first} value{'s' if first > 1 else ''}, down to "
            f"{eps[0]:.0e}) is under what double precision resolves at the sample points "
            f"({RESOLUTION_ULPS:.0e} ulp of their largest component); those values {what}")
