"""Finite phase response curves (eq. PRC) and the box-counting dimension of their graphs.

Z_e(θ) = Θ(x^γ(θ) + e) − θ, wrapped to (−π, π], where x^γ(θ) is the cycle point of asymptotic
phase θ (Sec. II.A).  The phase reference is the one of the phase problem: x^γ(θ) =
φ((θ − θ_c)/ω0 mod T0, x_c), with θ_c the Fourier-average phase of the cycle point x_c for the
same observable g (see :mod:`.cycle`), so Θ(x^γ(θ)) = θ up to the integration error provided Θ
uses the cycle's ω0.

The dimension of a PRC graph (Sec. IV: 1 + β where the curve Ω = {x^γ(θ) + e} meets the
phaseless set) is estimated by box counting on the sampled graph, with the graph treated as
continuous between samples (the oscillation, or "variation", method): a column of width δ is
covered by max(osc/δ, 1) boxes, osc the oscillation of the samples in it.  Counting
osc/δ rather than ⌊max/δ⌋ − ⌊min/δ⌋ + 1 removes most of the coarse-scale bias toward 1
(Weierstrass graphs of dimension 1.5: 1.47 instead of 1.44 from 2^18 samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model
from .cycle import CycleResult

TWO_PI = 2.0 * math.pi


def wrap_pi(a):
    """a wrapped to (−π, π]."""
    return math.pi - np.mod(math.pi - np.asarray(a, dtype=float), TWO_PI)


def cycle_states(model: Model, params: np.ndarray, cycle: CycleResult, thetas,
                 integrator: Integrator) -> tuple[np.ndarray, np.ndarray]:
    """States x^γ(θ) of the cycle at the phases ``thetas`` (any real values, taken mod 2π).

    ODEs: one trajectory from the cycle point x_c, sampled at the times ((θ − θ_c) mod 2π)/ω0
    (``integrator`` should be the cycle search's tight one).  Maps: the point of a long orbit
    on the invariant circle whose phase is nearest; its exact phase is returned in place of θ.
    Returns (phases (m,), states (m, n)); the phases equal ``thetas`` for ODEs.
    """
    thetas = np.asarray(thetas, dtype=float)
    params = np.asarray(params, dtype=np.float64)
    if thetas.ndim != 1:
        raise ValueError("thetas must be one-dimensional")
    if len(thetas) == 0:
        return thetas.copy(), np.empty((0, model.dim))
    if model.kind == "map":
        n_orbit = max(200_000, 20 * len(thetas))
        orbit = api.map_orbit(model, cycle.point, params, n_orbit)
        orbit_phase = (cycle.phase_of_point + cycle.omega0 * np.arange(n_orbit)) % TWO_PI
        order = np.argsort(orbit_phase)
        sorted_phase = orbit_phase[order]
        target = np.mod(thetas, TWO_PI)
        idx = np.searchsorted(sorted_phase, target).clip(1, n_orbit - 1)
        left_closer = (target - sorted_phase[idx - 1]) < (sorted_phase[idx] - target)
        idx = np.where(left_closer, idx - 1, idx)
        # Keep the caller's branch of θ (θ may lie outside [0, 2π)).
        used = thetas + wrap_pi(sorted_phase[idx] - target)
        return used, orbit[order][idx]
    times = np.mod(thetas - cycle.phase_of_point, TWO_PI) / cycle.omega0
    order = np.argsort(times, kind="stable")
    states, status = api.sample_trajectories(model, cycle.point[None, :], params, times[order],
                                             integrator=integrator)
    if status[0] != 0:
        name = api.STATUS_NAMES[int(status[0])]
        raise RuntimeError(f"integrating along the cycle failed ({name})")
    out = np.empty((len(thetas), model.dim))
    out[order] = states[0]
    return thetas.copy(), out


def perturbed_states(points: np.ndarray, e: np.ndarray) -> np.ndarray:
    """x^γ(θ_k) + e for every row (e of shape (n,))."""
    return np.asarray(points, dtype=float) + np.asarray(e, dtype=float)[None, :]


def finite_prc(phase_perturbed, reference) -> np.ndarray:
    """Z = Θ(x^γ(θ) + e) − θ_ref wrapped to (−π, π] (NaN stays NaN); ``reference`` is θ (eq.
    PRC) or the computed Θ(x^γ(θ))."""
    return wrap_pi(np.asarray(phase_perturbed, dtype=float) - np.asarray(reference, dtype=float))


@dataclass
class BoxCount:
    """Box counts N(δ) of a graph and the fitted dimension D (slope of ln N against ln 1/δ).

    ``columns`` m (δ = 1/m in units of the normalised axes), ``counts`` N, ``local_slopes``
    between successive m, ``fit`` the (first, last) index of the fitted range.
    """

    columns: np.ndarray
    counts: np.ndarray
    dimension: float
    stderr: float
    local_slopes: np.ndarray
    fit: tuple[int, int]
    n_samples: int


def _column_counts(u: np.ndarray, v: np.ndarray, m: int, cap: int | None) -> float:
    """Boxes of side 1/m covering the continuous graph through the samples (u sorted in
    [0, 1], v any real): per column max(m·osc, 1), osc = max v − min v over the column's
    samples and the first sample of the next column (the graph joins them); at most ``cap``."""
    col = np.minimum((u * m).astype(np.int64), m - 1)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    vmin = np.minimum.reduceat(v, starts)
    vmax = np.maximum.reduceat(v, starts)
    nxt = np.r_[starts[1:], len(v) - 1]
    vmin = np.minimum(vmin, v[nxt])
    vmax = np.maximum(vmax, v[nxt])
    per = np.maximum((vmax - vmin) * m, 1.0)
    if cap is not None:
        per = np.minimum(per, cap)
    return float(per.sum())


def graph_box_dimension(x, y, *, x_range: tuple[float, float] | None = None,
                        y_period: float | None = TWO_PI, y_range: tuple[float, float] | None = None,
                        columns=None, min_per_column: int = 4,
                        fit: tuple[int, int] | None = None) -> BoxCount:
    """Box-counting dimension of the graph {(x_k, y_k)} of a sampled function.

    x is normalised to [0, 1] over ``x_range`` (default its min–max).  With ``y_period`` (a
    circle-valued function such as a PRC), y is unwrapped along x (each jump taken the short
    way round) and normalised by the period, and no column needs more than m boxes; otherwise
    y is normalised over ``y_range`` (default its min–max).  ``columns``: the numbers m of box
    columns (default powers of 2 from 4 up to n / ``min_per_column``).  NaN samples are
    dropped.  ``fit``: the index range of ``columns`` fitted (default all).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    n = len(x)
    if n < 4 * min_per_column:
        raise ValueError(f"need at least {4 * min_per_column} finite samples, got {n}")
    x0, x1 = x_range if x_range is not None else (x[0], x[-1])
    if not x1 > x0:
        raise ValueError("x_range must be increasing")
    u = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    if y_period is not None:
        v = np.unwrap(y, period=y_period) / y_period
        cap_factor = 1
    else:
        y0, y1 = y_range if y_range is not None else (y.min(), y.max())
        v = (y - y0) / ((y1 - y0) or 1.0)
        cap_factor = None
    if columns is None:
        top = max(8, n // min_per_column)
        columns = 2 ** np.arange(2, int(math.log2(top)) + 1)
    columns = np.asarray(sorted(set(int(c) for c in columns)), dtype=np.int64)
    if len(columns) < 2:
        raise ValueError("need at least two box sizes")
    counts = np.array([_column_counts(u, v, int(m), None if cap_factor is None else int(m))
                       for m in columns], dtype=float)
    lx, ly = portable.log(columns.astype(float)), portable.log(counts)
    local = np.diff(ly) / np.diff(lx)
    lo, hi = fit if fit is not None else (0, len(columns) - 1)
    if not 0 <= lo < hi < len(columns):
        raise ValueError(f"fit range {fit} outside the {len(columns)} box sizes")
    sx, sy = lx[lo:hi + 1], ly[lo:hi + 1]
    slope, _, stderr = portable.line_fit(sx, sy)
    return BoxCount(columns, counts, slope, stderr, local, (lo, hi), n)
