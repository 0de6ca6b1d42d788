"""Is β settled? Verdicts for convergence and invariance studies, and nested sample grids.

A β printed at one horizon T and one sample size n_pt can be a finite-T or finite-n number
(FitzHugh–Rinzel's β rises from 0.62 at the paper's T = 4000 to 0.79 at T = 24000).  A study
computes β at several settings; the verdict is "converged" only when the last two agree within
``sigma`` combined standard errors and the last three do not move steadily one way by more than
that, else "still drifting", with the direction and size of the change.  An invariance study
(several sets A, Sec. IV's claim that β does not depend on A) is "consistent" when every β lies
within ``sigma`` errors of their weighted mean.  Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

AGREEMENT_SIGMA = 2.0
WEAK_ERROR = 0.1  # combined error of β above which agreement says nothing


@dataclass(frozen=True)
class Verdict:
    status: str  # "converged", "still drifting", "consistent", "inconsistent", "undetermined"
    # ("undetermined": too few values, or errors too large for agreement to mean anything)
    text: str


def _combined(a: float, b: float) -> float:
    return math.sqrt(a * a + b * b)


def drift_verdict(settings, betas, errors, *, name: str = "T",
                  sigma: float = AGREEMENT_SIGMA) -> Verdict:
    """Converged when the last two β agree within ``sigma`` combined errors.

    Nested levels share their points (a larger n_pt contains the smaller, a longer T the same
    trajectories), so √(σ1² + σ2²) overstates the error of their difference: the verdict leans
    towards "converged", and the three-step drift test is there to catch a slow trend."""
    b = np.asarray(betas, dtype=float)
    e = np.asarray(errors, dtype=float)
    if len(b) < 2 or not np.all(np.isfinite(b[-2:])):
        return Verdict("undetermined", "fewer than two finite values of beta: no verdict")
    if not np.all(np.isfinite(e[-2:]) & (e[-2:] > 0)):
        return Verdict("undetermined", "the last values of beta have no error bar: no verdict")
    err = _combined(*e[-2:])
    delta = b[-1] - b[-2]
    z = abs(delta) / err if err > 0 else math.inf
    pair = f"{name} = {settings[-2]:g} -> {settings[-1]:g}"
    if z <= sigma and err > WEAK_ERROR:
        return Verdict("undetermined", f"undetermined: beta changes by {delta:+.3f} over "
                                       f"{pair}, but the combined error {err:.2f} is too large "
                                       "to tell; use more sample points")
    if z <= sigma and len(b) >= 3 and np.all(np.isfinite(b[-3:])):
        # Each step within the errors, but three values moving the same way by more than the
        # errors allow: a slow drift, not convergence.
        steps = np.diff(b[-3:])
        z3 = abs(b[-1] - b[-3]) / _combined(e[-1], np.nan_to_num(e[-3], nan=e[-1]))
        if np.all(steps > 0) or np.all(steps < 0):
            if z3 > sigma:
                trend = "rising" if steps[0] > 0 else "falling"
                return Verdict("still drifting", (
                    f"still drifting ({trend}): the last step is within the errors, but beta "
                    f"moves {b[-1] - b[-3]:+.3f} over {name} = {settings[-3]:g} -> "
                    f"{settings[-1]:g} ({z3:.1f} standard errors); {b[0]:.3f} at {name} = "
                    f"{settings[0]:g} to {b[-1]:.3f} at {settings[-1]:g}"))
    if z <= sigma:
        return Verdict("converged", f"converged: beta changes by {delta:+.3f} over {pair}, "
                                    f"within {sigma:g} standard errors ({z:.1f})")
    trend = "rising" if delta > 0 else "falling"
    span = f"{b[0]:.3f} at {name} = {settings[0]:g} to {b[-1]:.3f} at {settings[-1]:g}"
    return Verdict("still drifting", f"still drifting ({trend}): beta changes by {delta:+.3f} "
                                     f"over {pair}, {z:.1f} standard errors; {span}")


def invariance_verdict(betas, errors, *, sigma: float = AGREEMENT_SIGMA) -> tuple[Verdict, dict]:
    """β on several sets A: their weighted mean, spread, and whether they agree."""
    b = np.asarray(betas, dtype=float)
    e = np.asarray(errors, dtype=float)
    ok = np.isfinite(b) & np.isfinite(e) & (e > 0)
    stats = {"mean": float(np.nanmean(b)) if np.any(np.isfinite(b)) else math.nan,
             "std": float(np.nanstd(b, ddof=1)) if np.isfinite(b).sum() > 1 else math.nan,
             "spread": float(np.nanmax(b) - np.nanmin(b)) if np.any(np.isfinite(b))
             else math.nan}
    if ok.sum() < 2:
        return Verdict("undetermined", "fewer than two finite values of beta: no verdict"), stats
    w = 1.0 / e[ok] ** 2
    mean = float(np.sum(w * b[ok]) / np.sum(w))
    z = np.abs(b[ok] - mean) / e[ok]
    stats["weighted_mean"] = mean
    stats["max_sigma"] = float(z.max())
    if z.max() <= sigma:
        return Verdict("consistent", f"consistent: the {ok.sum()} values of beta lie within "
                                     f"{z.max():.1f} standard errors of their weighted mean "
                                     f"{mean:.3f} (spread {stats['spread']:.3f})"), stats
    return Verdict("inconsistent", f"inconsistent: beta spreads over {stats['spread']:.3f}; "
                                   f"the farthest value is {z.max():.1f} standard errors from the "
                                   f"weighted mean {mean:.3f}"), stats


def nested_sizes_valid(sizes) -> str | None:
    """None if the sizes increase and the largest is a multiple of each (so every level is
    every k-th point of the finest grid), else why not."""
    sizes = list(sizes)
    if len(sizes) < 2:
        return "give at least two sample sizes"
    if min(sizes) < 2:
        return "every sample size must be at least 2"
    for a, b in zip(sizes, sizes[1:]):
        if b <= a:
            return f"the sizes must increase ({a} then {b})"
    finest = sizes[-1]
    for n in sizes[:-1]:
        if finest % n:
            return (f"the largest size {finest} is not a multiple of {n}: each level takes "
                    "every k-th point of the finest grid, so the largest size must be a "
                    "multiple of every other")
    return None


def size_grid(start: float, stop: float, finest: int) -> np.ndarray:
    """The finest grid of a sample-size study: ``linspace(start, stop, finest)``, the grid a
    psc run with n_pt = finest uses, so its phases can be reused; level n is every
    (finest / n)-th point of it (:func:`level_rows`)."""
    return np.linspace(start, stop, finest)


def level_rows(finest: int, n: int) -> np.ndarray:
    """Indices into the finest grid of the n points of level n: every (finest / n)-th."""
    return np.arange(0, finest, finest // n)


def new_indices(sizes) -> list[np.ndarray]:
    """For each level, the indices into the finest grid of the points it adds."""
    finest = sizes[-1]
    seen = np.zeros(finest, dtype=bool)
    out = []
    for n in sizes:
        idx = level_rows(finest, n)
        fresh = idx[~seen[idx]]
        seen[idx] = True
        out.append(fresh)
    return out


def nested_size_study(phases_of, sizes, estimate) -> list[tuple[int, object, int]]:
    """β at each nested sample size.

    ``phases_of(idx)`` returns (center (k,), minus (k, m), plus (k, m)) for the points of the
    finest grid with indices ``idx``; it is called once per level with only the new points.
    ``estimate(center, minus, plus)`` returns a SensitivityResult.  Returns, per level, (n_pt,
    result, number of points integrated for it).
    """
    finest = sizes[-1]
    center = minus = plus = None
    out = []
    for n, idx in zip(sizes, new_indices(sizes)):
        c, lo, hi = phases_of(idx)
        if center is None:
            center = np.full(finest, np.nan)
            minus = np.full((finest, lo.shape[1]), np.nan)
            plus = np.full((finest, lo.shape[1]), np.nan)
        center[idx], minus[idx], plus[idx] = c, lo, hi
        rows = level_rows(finest, n)
        out.append((n, estimate(center[rows], minus[rows], plus[rows]), len(idx)))
    return out
