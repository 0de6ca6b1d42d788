"""Adaptive stratified sampling of the set A for ⟨f⟩(ε) (variance reduction for Sec. IV).

⟨f⟩(ε) = (1/|A|) ∫_A f̃(x, ε) dx is a Lebesgue average whose integrand, for a fractal phase,
is zero except near the isochron jumps: a uniform sample spends most phase evaluations where
f̃ = 0.  Here A = [a, b] is cut into strata (sub-intervals, "leaves") that are refined where
f̃ > 0 or where neighbouring sample phases jump, and the points are given to the strata by a
Neyman-type allocation.

Rounds r = 0..R−1 (round 0 is the uniform pass).  In round r the density on A is piecewise
constant on the leaves,
    q_r ∝ (1 − δ) W_h S_h / Σ_k W_k S_k + δ W_h / |A|     (W_h the leaf's length),
with S_h the standard deviation in leaf h of each point's share of the linearised slope,
z = Σ_j (c_j / ⟨f⟩_j) f̃_j (c_j the least-squares weights of ln ε_j), modelled from the earlier
rounds (see :func:`_scores`): n_h ∝ W_h S_h is the Neyman allocation for α, and the defensive
share δ bounds every weight by 1/δ times the uniform one, so a stratum whose jumps the earlier
rounds missed costs at most that factor in variance.
Its N_r points are drawn one per cell of equal q_r-mass (u_i = (i + U_i)/N_r through the
inverse CDF): each leaf gets its allocated count to within one, and the round's estimate
    Î_r(ε) = (1/N_r) Σ_i f̃(x_i, ε) / (|A| q_r(x_i))  = Σ_h W_h ȳ_h / |A|  (integer counts)
is unbiased whatever the allocation.  The rounds are combined with weights λ_r fixed before
the round is drawn (λ_0 = 0: the uniform pass only places the strata; λ_r ∝ N_r after it),
so ⟨f⟩ = Σ λ_r Î_r stays an exactly unbiased estimate of the Lebesgue average on A (a pooled
mean per stratum would not be: a stratum sampled more *because* its pilot points were large
is biased low).  Sample points outside the basin (f̃ NaN) are left out by a ratio estimate
over A ∩ B (consistent, no longer exactly unbiased).

Errors: per round, the covariance over ε of Î_r from differences of adjacent cells (collapsed
strata: conservative), summed with λ_r², carried to α by the delta method for the least-squares
slope of ln⟨f⟩ against ln ε; and a bootstrap that resamples the points within each stratum.
Pure numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import portable
from .sensitivity import (
    Region,
    SlopeFit,
    first_estimator_fit,
    fit_power_law,
    range_indices,
    small_epsilon_alternative,
)

DEFAULT_ROUNDS = (0.1, 0.15, 0.3, 0.45)  # budget fractions; round 0 is the uniform pass
PRIOR_WEIGHT = 0.2  # pseudo-points at the parent stratum's score in a leaf's score
MIN_SPLIT_POINTS = 4  # a stratum is bisected only while it holds at least this many points


@dataclass
class StratifiedResult:
    """⟨f⟩(ε) from an adaptive stratified sample, its covariance, and the slope α."""

    epsilon: np.ndarray  # (m,)
    mean_f: np.ndarray  # (m,) unbiased stratified estimate of ⟨f⟩
    cov: np.ndarray  # (m, m) covariance of mean_f (adjacent-cell differences)
    fit: SlopeFit  # α; fit.stderr = bootstrap within strata
    delta_stderr: float  # α's standard error from ``cov`` by the delta method
    points: np.ndarray  # (n,) every sample point, in draw order
    f: np.ndarray  # (n, m) f̃ of every point
    weight: np.ndarray  # (n,) λ_r / (N_r q_r(x)) / |A|: ⟨f⟩ = Σ weight f̃ (all valid)
    round_of: np.ndarray  # (n,) the round each point belongs to
    edges: np.ndarray  # (K + 1,) the final strata
    n_evaluations: int  # phase evaluations spent (points × evals_per_point)
    boot_alpha: np.ndarray  # (n_boot,)
    resolvable: float = 0.0  # smallest ε that double precision resolves at A (0: any)
    # as SensitivityResult.small_epsilon (bootstrap within strata, seed + 2)
    small_epsilon: SlopeFit | None = None

    @property
    def alpha(self) -> float:
        return self.fit.slope

    @property
    def beta(self) -> float:
        return 1.0 - self.fit.slope

    @property
    def mean_f_stderr(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))

    def weighted_mean(self, values: np.ndarray) -> np.ndarray:
        """The same stratified estimate for another function of the points (n, k) -> (k,),
        e.g. the indicator f̃ > δθ for μ(M_δθ(ε))."""
        return _combine(values, self.weight)


def _combine(values, weight) -> np.ndarray:
    """Σ weight · value over the valid entries, as a ratio over the valid measure when some
    values are NaN (A ∩ B), per column."""
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(values)
    num = np.where(ok, values, 0.0) * weight[:, None]
    num = num.sum(axis=0)
    if ok.all():
        return num
    den = (ok * weight[:, None]).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def _draw(edges: np.ndarray, mass: np.ndarray, n: int, rng: np.random.Generator):
    """n points, one per cell of equal ``mass`` (piecewise constant on the leaves): the
    points, their leaf index and the density q (per unit length) there."""
    cum = np.concatenate([[0.0], np.cumsum(mass)])
    cum /= cum[-1]
    u = (np.arange(n) + rng.random(n)) / n
    leaf = np.clip(np.searchsorted(cum, u, side="right") - 1, 0, len(mass) - 1)
    while True:  # skip leaves of zero mass (u landing on their edge)
        bad = mass[leaf] <= 0
        if not bad.any():
            break
        leaf[bad] += 1
    width = np.diff(edges)
    frac = (u - cum[leaf]) / (cum[leaf + 1] - cum[leaf])
    x = edges[leaf] + np.clip(frac, 0.0, 1.0) * width[leaf]
    q = (mass[leaf] / mass.sum()) / width[leaf]
    return x, leaf, q


def _active(f: np.ndarray, center: np.ndarray | None, eps: np.ndarray, jump_tol: float):
    """Per point (sorted by position): the smallest ε at which f̃ > 0 (a jump lies within it;
    inf if none), and whether its phase jumps by more than ``jump_tol`` from the next
    point's."""
    hit = np.nan_to_num(f) > 0
    reach = np.where(hit, eps[None, :], np.inf).min(axis=1)
    jump = np.zeros(len(f), dtype=bool)
    if center is not None and len(center) > 1:
        d = np.abs(portable.wrap_angle(center[1:] - center[:-1]))
        j = np.nan_to_num(d, nan=np.pi) > jump_tol
        jump[:-1] |= j
    return reach, jump


def _refine(edges, x, reach, jump, min_width):
    """Bisect, recursively, every stratum that holds ≥ MIN_SPLIT_POINTS points and either a
    jump finer than itself (a point with f̃ > 0 at an ε below half its width, or two successive
    points whose phases differ by more than the jump tolerance) or points that disagree on
    the smallest ε at which f̃ > 0 (the edge of a jump's ε-neighbourhood runs through it)."""
    out = [edges[0]]
    order = np.argsort(x)
    xs, rc, jp = x[order], reach[order], jump[order]

    def split(lo, hi):
        i, j = np.searchsorted(xs, [lo, hi])
        w = hi - lo
        r = rc[i:j]
        fine = j - i >= MIN_SPLIT_POINTS and (np.any(r < 0.5 * w) or np.any(r != r[0]) or
                                               np.any(jp[i:max(i, j - 1)]))
        if fine and w > 2 * min_width:
            mid = 0.5 * (lo + hi)
            split(lo, mid)
            split(mid, hi)
        else:
            out.append(hi)

    for lo, hi in zip(edges[:-1], edges[1:]):
        split(lo, hi)
    return np.array(out)


def _scores(edges, x, f, prior_edges, prior_score, F, c, eps, inside):
    """S_h per leaf: the standard deviation in the leaf of z = Σ_j g_j f̃_j, g_j = c_j / ⟨f⟩_j
    with c_j the least-squares weights of ln ε_j, i.e. of each point's share of the linearised
    slope: Σ_h W_h² S_h² / n_h is the variance of α and n_h ∝ W_h S_h its Neyman allocation.

    Few points per leaf cannot give that variance directly, so it is modelled: the sets where
    f̃(·, ε) > 0 are nested in ε (a point within ε of a jump is within every larger ε), so
    E_h[f̃_j f̃_k] ≈ M_h,min(j,k) with M_hj = E_h[f̃_j²], and
        S_h² = Σ_i M_hi (G_i² − G_{i+1}²) − (Σ_j g_j m_hj)²,   G_i = Σ_{k≥i} g_k,
    m_hj = E_h[f̃_j].  Below the smallest ε at which a leaf's points saw f̃ > 0, M_hj and m_hj
    are extrapolated with the current slope (∝ ε^α) where ``inside`` says the leaf holds a
    jump (which keeps f̃ > 0 at smaller ε), and a leaf that holds a jump but saw no f̃ > 0 gets
    the hit rate (2ε/w)^α.  A fraction of a pseudo-point at the score of the stratum a leaf
    was cut from keeps a thinly sampled leaf from 0."""
    K = len(edges) - 1
    leaf = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, K - 1)
    use = np.isfinite(F) & (F > 0)
    if not use.any():
        return np.ones(K)
    cnt = np.bincount(leaf, minlength=K)
    f0 = np.where(np.isfinite(f), f, 0.0)
    M = np.stack([np.bincount(leaf, weights=f0[:, j] ** 2, minlength=K)
                  for j in range(len(eps))], axis=1) / np.maximum(cnt, 1)[:, None]
    mean = np.stack([np.bincount(leaf, weights=f0[:, j], minlength=K)
                     for j in range(len(eps))], axis=1) / np.maximum(cnt, 1)[:, None]
    lf = portable.log(np.where(use, F, np.nan))
    alpha = portable.line_fit(portable.log(eps[use]), lf[use])[0] if use.sum() >= 2 else 1.0
    alpha = float(np.clip(alpha, 0.0, 1.0))
    seen = M > 0
    first = np.where(seen.any(axis=1), np.argmax(seen, axis=1), len(eps))
    # only where a jump is inside the leaf (a jump seen only from outside leaves f̃ = 0 in
    # the leaf at small ε)
    for h in np.flatnonzero((first > 0) & (first < len(eps)) & inside):
        k = first[h]
        scale = portable.power(eps[:k] / eps[k], alpha)
        M[h, :k] = M[h, k] * scale
        mean[h, :k] = mean[h, k] * scale
    # a leaf known to hold a jump (successive phases differ) whose points saw no f̃ > 0:
    # the hit rate of a jump inside a leaf of width w, (2ε/w)^α, at the typical f̃ of a hit
    hits = f0 > 0
    if hits.any():
        f1, f2 = float(f0[hits].mean()), float((f0[hits] ** 2).mean())
        width = np.diff(edges)
        for h in np.flatnonzero(inside & (first == len(eps))):
            rate = np.minimum(1.0, portable.power(2 * eps / width[h], alpha))
            M[h], mean[h] = f2 * rate, f1 * rate
    g = np.where(use, c / np.where(use, F, 1.0), 0.0)
    G = np.cumsum(g[::-1])[::-1]
    G1 = np.append(G[1:], 0.0)
    s2 = np.maximum(portable.matvec(M, G ** 2 - G1 ** 2) - portable.matvec(mean, g) ** 2, 0.0)
    mids = 0.5 * (edges[:-1] + edges[1:])
    parent = np.clip(np.searchsorted(prior_edges, mids, side="right") - 1, 0,
                     len(prior_score) - 1)
    s2 = (s2 * cnt + PRIOR_WEIGHT * prior_score[parent] ** 2) / (cnt + PRIOR_WEIGHT)
    return np.sqrt(s2)


def _jump_inside(edges, xs, reach, jump):
    """Per leaf: does it hold a jump?  Two successive points in it whose phases jump, or a
    point x with f̃ > 0 at ε = reach whose [x − ε, x + ε] lies in the leaf (xs sorted)."""
    K = len(edges) - 1
    leaf = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, K - 1)
    out = np.zeros(K, dtype=bool)
    same = np.append(leaf[1:] == leaf[:-1], False)
    out[leaf[jump & same]] = True
    lo, hi = edges[leaf], edges[leaf + 1]
    ok = np.isfinite(reach) & (xs - reach >= lo) & (xs + reach <= hi)
    out[leaf[ok]] = True
    return out


def _round_cov(y: np.ndarray) -> np.ndarray:
    """Covariance over ε of mean(y) for one point per cell: Σ over adjacent pairs of
    (y_a − y_b)(y_a − y_b)ᵀ / N² (collapsed strata, conservative)."""
    n = y.shape[0]
    if n < 2:
        return np.full((y.shape[1], y.shape[1]), np.nan)
    k = n // 2
    d = y[0:2 * k:2] - y[1:2 * k:2]
    return portable.gram(d) * (n / (2 * k)) / n ** 2


def _slope_weights(eps, lo, hi):
    x = portable.log(eps[lo:hi + 1])
    c = np.zeros(len(eps))
    c[lo:hi + 1] = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    return c


def _groups(leaf: np.ndarray) -> np.ndarray:
    """Bootstrap groups: the strata, consecutive strata with a single point merged until the
    group holds two (collapsed strata)."""
    uniq, cnt = np.unique(leaf, return_counts=True)
    gid = np.empty(len(uniq), dtype=int)
    k, held = 0, 0
    for i, c in enumerate(cnt):
        gid[i] = k
        held += c
        if held >= 2:
            k, held = k + 1, 0
    if held and k > 0:  # a trailing lone stratum joins the group before
        gid[gid == k] = k - 1
    return gid[np.searchsorted(uniq, leaf)]


def stratified_sensitivity(phase_pairs: Callable[[np.ndarray], np.ndarray],
                           interval: tuple[float, float], eps, budget: int, *,
                           evals_per_point: int | None = None, seed: int = 0,
                           rounds=DEFAULT_ROUNDS, defensive: float = 0.25,
                           center_phase: Callable[[np.ndarray], np.ndarray] | None = None,
                           jump_tol: float = 0.5, fit_range=None,
                           region: Region | None = None,
                           n_boot: int = 200, resolvable: float = 0.0) -> StratifiedResult:
    """⟨f⟩(ε) on A = [a, b] by adaptive stratified sampling, and α with its errors.

    ``phase_pairs(points (n,))`` returns f̃ (n, m), one column per ε (NaN outside the basin);
    each point costs ``evals_per_point`` phase evaluations (default 1 + 2m: the point and its
    two neighbours per ε), and ``budget`` phase evaluations are spent in all.
    ``center_phase(points)``, if given, returns Θ of the points (free when ``phase_pairs``
    computed it) for the neighbouring-jump test; ``fit_range`` = (ε_min, ε_max) fixes the
    scaling range, None finds it on ⟨f⟩ with ``region`` as :func:`estimate_sensitivity` does,
    above the ε that double precision resolves (``resolvable``, as there); the allocation
    aims at the slope over every resolved ε whatever the region.
    """
    eps = np.asarray(eps, dtype=float)
    if np.any(np.diff(eps) <= 0):
        raise ValueError("eps must be increasing")
    m = len(eps)
    a, b = map(float, interval)
    length = b - a
    epp = evals_per_point or 1 + 2 * m
    n_points = int(budget) // epp
    fr = np.asarray(rounds, dtype=float)
    fr = fr / fr.sum()
    sizes = np.maximum(np.floor(fr * n_points).astype(int), 2)
    sizes[-1] = max(2, n_points - sizes[:-1].sum())
    lambdas = sizes / sizes[1:].sum() if len(sizes) > 1 else np.ones(1)
    if len(sizes) > 1:
        lambdas[0] = 0.0
    first = int(np.searchsorted(eps, resolvable)) if resolvable > 0 else 0
    lo_fit, hi_fit = (min(first, m - 2), m - 1) if fit_range is None else \
        range_indices(eps, fit_range)
    c = _slope_weights(eps, lo_fit, hi_fit)
    rng = np.random.default_rng(seed)
    k0 = max(1, sizes[0] // MIN_SPLIT_POINTS)
    edges = np.linspace(a, b, k0 + 1)
    score = np.zeros(k0)  # no prior before the uniform pass: its leaves score from data
    xs, fs, ws, rs, ys, leaves = [], [], [], [], [], []
    covs = np.zeros((m, m))
    for r, n_r in enumerate(sizes):
        width = np.diff(edges)
        total = np.sum(width * score)
        mass = (1 - defensive) * width * score / total + defensive * width / length \
            if total > 0 else width / length
        x, leaf, q = _draw(edges, mass, int(n_r), rng)
        f = np.asarray(phase_pairs(x), dtype=float).reshape(len(x), m)
        y = f / (q[:, None] * length)  # mean(y) = Î_r
        yy = np.where(np.isfinite(y), y, 0.0)
        covs += lambdas[r] ** 2 * _round_cov(yy)
        xs.append(x)
        fs.append(f)
        ws.append(lambdas[r] / (n_r * q * length))
        rs.append(np.full(len(x), r))
        ys.append(yy)
        leaves.append(leaf)
        if r == len(sizes) - 1:
            break
        # refine the strata and re-estimate their scores from every point so far
        X, Fm = np.concatenate(xs), np.concatenate(fs)
        order = np.argsort(X)
        center = center_phase(X[order]) if center_phase is not None else None
        reach, jump = np.empty(len(X)), np.zeros(len(X), dtype=bool)
        reach[order], jump[order] = _active(Fm[order], center, eps, jump_tol)
        # the current estimate of ⟨f⟩ (all rounds pooled: it only steers the allocation)
        Fhat = np.nanmean(np.concatenate(ys), axis=0)
        new_edges = _refine(edges, X, reach, jump, min_width=length * 1e-12)
        inside = _jump_inside(new_edges, X[order], reach[order], jump[order])
        score = _scores(new_edges, X, Fm, edges, score, Fhat, c, eps, inside)
        edges = new_edges
    points = np.concatenate(xs)
    f_all = np.concatenate(fs)
    weight = np.concatenate(ws)
    round_of = np.concatenate(rs)
    mean_f = _combine(f_all, weight)
    fit = first_estimator_fit(eps, mean_f, fit_range, region, first=first,
                              resolvable=resolvable)
    c = _slope_weights(eps, fit.lo, fit.hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(c != 0, c / mean_f, 0.0)
    finite = np.all(np.isfinite(g))
    delta_se = float(np.sqrt(max(portable.quadratic_form(g, covs), 0.0))) if finite else np.nan
    # bootstrap within strata: resample each round's points inside their stratum
    groups = []
    for r in range(len(sizes) if n_boot > 0 else 0):
        gr = _groups(leaves[r])
        order = np.argsort(gr, kind="stable")
        _, start, cnt = np.unique(gr[order], return_index=True, return_counts=True)
        gi = np.searchsorted(np.unique(gr), gr)
        groups.append((order, start[gi], cnt[gi]))
    offs = np.concatenate([[0], np.cumsum(sizes)])

    def boot_slopes(lo, hi, brng):
        out = np.empty(n_boot)
        log_eps = portable.log(eps[lo:hi + 1])
        for k in range(n_boot):
            idx = np.concatenate([offs[r] + order[st + (brng.random(len(st)) * ct).astype(int)]
                                  for r, (order, st, ct) in enumerate(groups)])
            mf = _combine(f_all[idx], weight[idx])
            out[k] = portable.log_slope(log_eps, mf[lo:hi + 1])
        return out

    boot = np.full(n_boot, np.nan)
    if n_boot > 0 and np.isfinite(fit.slope):
        boot = boot_slopes(fit.lo, fit.hi, np.random.default_rng(seed + 1))
        fit.stderr = float(np.nanstd(boot, ddof=1))
    small = small_epsilon_alternative(eps, mean_f, fit, region, fit_range, first=first)
    if small is not None and n_boot > 0:
        small.stderr = float(np.nanstd(boot_slopes(small.lo, small.hi,
                                                   np.random.default_rng(seed + 2)), ddof=1))
    return StratifiedResult(eps, mean_f, covs, fit, delta_se, points, f_all, weight, round_of,
                            edges, int(len(points) * epp), boot, float(resolvable),
                            small_epsilon=small)


def as_sensitivity(res: StratifiedResult, *, delta_theta=(0.5,),
                   region: Region | None = None, fit_range=None):
    """The stratified result as a :class:`SensitivityResult` (points sorted along A): ⟨f⟩,
    μ(M_δθ(ε)) and the local slopes are the stratified (weighted) estimates; no tail
    diagnostics (they assume equal weights)."""
    from .sensitivity import SensitivityResult, local_slopes

    eps = res.epsilon
    order = np.argsort(res.points)
    f = res.f[order]
    dts = np.atleast_1d(np.asarray(delta_theta, dtype=float))
    frac = np.array([res.weighted_mean(np.where(np.isfinite(res.f), res.f > d, np.nan))
                     for d in dts])
    fits_m = []
    for k in range(len(dts)):
        if fit_range is not None:
            fits_m.append(fit_power_law(eps, frac[k], lo=res.fit.lo, hi=res.fit.hi))
        else:
            fits_m.append(fit_power_law(eps, frac[k], region=region))
    valid = np.any(np.isfinite(f), axis=1)
    slopes = local_slopes(eps, res.mean_f)
    contribution = np.where(np.isfinite(res.f), res.f, 0.0) * res.weight[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        n_effective = contribution.sum(axis=0) ** 2 / (contribution ** 2).sum(axis=0)
    return SensitivityResult(eps, f[valid], res.mean_f, dts, frac, res.fit, 0.0, fits_m,
                             1.0 - slopes, np.sqrt(eps[1:] * eps[:-1]), int(valid.sum()),
                             len(f), None, res.resolvable,
                             mean_f_stderr=np.sqrt(np.clip(np.diag(res.cov), 0.0, None)),
                             n_effective=n_effective, small_epsilon=res.small_epsilon)
