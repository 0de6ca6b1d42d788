"""How many sample points an estimate of ⟨f⟩ rests on (heavy-tail diagnostics for Sec. IV).

At small ε the two-point sensitivity f̃(x_k, ε) is zero for almost every sample point and of
order δθ for the few whose ε-neighbourhood crosses an isochron jump, so ⟨f⟩ can be carried by
a handful of points.  Per ε this module reports the share of Σf carried by the top 1% and the
top 10 points, the effective number of points n_eff = (Σf)² / Σf² (n for equal values, 1 when
one point carries everything), and the sample size that would give ⟨f⟩ to a target relative
error, n · (s / (⟨f⟩ √n) / target)².  A split into interleaved subsets of A gives a second
error bar for α, since the bootstrap treats the nested ε scales as independent and they are not.
Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import portable

MIN_EFFECTIVE_POINTS = 30.0  # below this n_eff, ⟨f⟩ at that ε rests on too few points
TOP10_WARN_SHARE = 0.5  # ... or when the 10 largest f̃ carry more than this share of Σf
TARGET_RELATIVE_ERROR = 0.1  # the precision of ⟨f⟩ the "points needed" figure aims at
N_SUBSETS = 4


@dataclass
class TailDiagnostics:
    """Per-ε evidence of how concentrated ⟨f⟩ is, and the warnings it raises."""

    top1pct_share: np.ndarray  # (m,) share of Σf carried by the top 1% of the points
    top10_share: np.ndarray  # (m,) share carried by the 10 largest values
    n_effective: np.ndarray  # (m,) (Σf)² / Σf²
    n_above: np.ndarray  # (k, m) points with f̃ > δθ, per δθ
    relative_error: np.ndarray  # (m,) standard error of ⟨f⟩ over ⟨f⟩
    n_needed: np.ndarray  # (m,) sample size for TARGET_RELATIVE_ERROR on ⟨f⟩
    alpha_subsets: np.ndarray  # (N_SUBSETS,) α fitted on each interleaved subset of A
    alpha_subset_stderr: float  # std(α_subsets) / √N_SUBSETS
    warnings: list[str] = field(default_factory=list)


def _shares(f: np.ndarray, top: int) -> np.ndarray:
    total = f.sum(axis=0)
    top = min(max(top, 1), f.shape[0])
    largest = -np.sort(-f, axis=0)[:top].sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, largest / np.where(total > 0, total, 1.0), np.nan)


def subset_labels(n: int, n_subsets: int = N_SUBSETS) -> np.ndarray:
    """The subset of each of n equally spaced sample points: interleaved along A, with the
    points k and n - 1 - k always together.  Plain interleaving (k mod n_subsets) makes the
    subsets mirror images of one another on a segment symmetric about its centre (the VdP and
    Lorenz sets A are), so on a symmetric phase field two pairs of subsets agree exactly and
    the subset error bar comes out far too small."""
    k = np.arange(n)
    return np.minimum(k, n - 1 - k) % n_subsets


def subset_slopes(f: np.ndarray, eps: np.ndarray, lo: int, hi: int,
                  n_subsets: int = N_SUBSETS) -> np.ndarray:
    """α = slope of ln⟨f⟩ over eps[lo:hi+1] on each of ``n_subsets`` interleaved subsets of
    the sample points (each spans A uniformly: see :func:`subset_labels`)."""
    x = portable.log(eps[lo:hi + 1])
    out = np.full(n_subsets, np.nan)
    labels = subset_labels(f.shape[0], n_subsets)
    for s in range(n_subsets):
        sub = f[labels == s, lo:hi + 1]
        if sub.shape[0] == 0:
            continue
        ok = np.isfinite(sub)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[s] = portable.log_slope(x, np.where(ok, sub, 0.0).sum(axis=0) / ok.sum(axis=0))
    return out


def tail_diagnostics(f: np.ndarray, eps: np.ndarray, delta_theta, lo: int, hi: int
                     ) -> TailDiagnostics:
    """Diagnostics of f̃ (n valid points, m ε) with the fit range eps[lo:hi+1]."""
    alphas = subset_slopes(f, eps, lo, hi)
    valid = np.isfinite(f)
    counts = valid.sum(axis=0)  # per ε, as in mean_sensitivity
    f = np.where(valid, f, 0.0)
    n = f.shape[0]
    total = f.sum(axis=0)
    squares = (f ** 2).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        n_eff = np.where(squares > 0, total ** 2 / np.where(squares > 0, squares, 1.0), 0.0)
        mean = total / np.maximum(counts, 1)
        var = (squares - counts * mean ** 2) / np.maximum(counts - 1, 1)
        sd = np.sqrt(np.maximum(var, 0.0))
        rel = np.where(mean > 0, sd / (np.where(mean > 0, mean, 1.0) *
                                       np.sqrt(np.maximum(counts, 1))), np.nan)
    n_needed = np.ceil(counts * (rel / TARGET_RELATIVE_ERROR) ** 2)
    dts = np.atleast_1d(np.asarray(delta_theta, dtype=float))
    n_above = np.array([(f > d).sum(axis=0) for d in dts])
    top1 = _shares(f, math.ceil(0.01 * n))
    top10 = _shares(f, 10)
    finite = alphas[np.isfinite(alphas)]
    sub_se = float(np.std(finite, ddof=1) / math.sqrt(len(finite))) if len(finite) > 1 \
        else float("nan")
    warnings = []
    fit = slice(lo, hi + 1)
    # Only jumps (f̃ above δθ) make a concentrated average fragile: a smooth Θ with a steep
    # stretch also concentrates ⟨f⟩, but every f̃ there scales like ε and the slope is sound.
    jumps = n_above.max(axis=0)[fit] > 0
    thin = np.flatnonzero(((n_eff[fit] < MIN_EFFECTIVE_POINTS) |
                           (np.nan_to_num(top10[fit]) > TOP10_WARN_SHARE)) & jumps) + lo
    if len(thin):
        j = int(thin[np.argmin(n_eff[thin])])
        need = n_needed[j]
        warnings.append(
            f"<f> rests on few sample points at {len(thin)} of the {hi - lo + 1} fitted "
            f"epsilon (worst: epsilon = {eps[j]:.1e}, about {n_eff[j]:.0f} effective points; "
            f"the 10 largest carry {100 * np.nan_to_num(top10[j]):.0f}% of <f>); about "
            f"{need:.0f} points would give <f> there to {100 * TARGET_RELATIVE_ERROR:.0f}% if "
            "these few large values are isochron jumps; if they are integration noise (they "
            "change with a tighter rtol or a longer horizon), tighten the integration instead")
    return TailDiagnostics(top1, top10, n_eff, n_above, rel, n_needed, alphas, sub_se, warnings)
