"""Elementwise math and small fits that give the same bits on every x86-64 machine.

numpy dispatches its float64 transcendental functions by CPU: on a machine with AVX-512
(``X86_V4``) ``np.arctan2`` (hence ``np.angle``), ``np.log``, ``np.exp``, ``np.power`` and
others run SIMD implementations that differ from the C library's in the last bits, while an
AVX2 machine runs the C library's (``numpy._core._multiarray_umath.__cpu_targets_info__``
lists the targets per function).  Least squares through BLAS (``np.linalg.lstsq``,
``np.polyfit``, ``@``) sum in an order chosen by the BLAS kernel of the CPU.

A phase is the angle of a Fourier average, and ⟨f̃⟩ at ε = 1e-6 is a difference of phases
that keeps only ten of their sixteen digits, so one ulp of a phase moves β by about 1e-9
relative.  Every number that enters a result therefore goes through this module instead:

- the elementwise functions call the C library's (``math.*`` in compiled code, the same call
  the kernels make), never numpy's dispatched loops;
- sums are ``math.fsum`` (correctly rounded, independent of order and vector width), and the
  straight-line fit is the closed form on such sums, never BLAS.

numpy's element-wise arithmetic (+, −, ×, ÷, sqrt, mod, min/max) is IEEE-exact and the same
everywhere, and so are its pairwise sums for a given array length, so those are used as they
are.
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np


@numba.vectorize(["float64(float64, float64)"], cache=True)
def _atan2(y, x):
    return math.atan2(y, x)


@numba.vectorize(["float64(float64)"], cache=True)
def _log(x):
    return math.log(x)


@numba.vectorize(["float64(float64)"], cache=True)
def _exp(x):
    return math.exp(x)


@numba.vectorize(["float64(float64, float64)"], cache=True)
def _pow(x, y):
    return x ** y


@numba.vectorize(["float64(float64)"], cache=True)
def _log10(x):
    return math.log10(x)


def _real(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64)


def _as_given(out):
    """A ufunc's result as the argument was: a float for a scalar, else the array."""
    return float(out) if np.ndim(out) == 0 else out


PERTURB_ULPS_ENV = "FRACTALISO_PERTURB_ULPS"
"""Set to k > 0, every angle moves by k ulps, up or down by a hash of its bits: how the spread run
(``reproduce --quick --measure-spread``) measures what one ulp of a phase does to each row."""


def _perturbed(out: np.ndarray, ulps: int) -> np.ndarray:
    bits = np.atleast_1d(np.asarray(out, dtype=np.float64)).view(np.uint64)
    up = ((bits * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(63)).astype(bool)
    up = up.reshape(np.shape(out))
    target = np.where(up, np.inf, -np.inf)
    for _ in range(ulps):
        out = np.nextafter(out, target)
    return out


def angle(z) -> np.ndarray | float:
    """arg z = atan2(Im z, Re z) in (−π, π], as ``np.angle`` but the C library's atan2."""
    z = np.asarray(z)
    out = _atan2(_real(z.imag), _real(z.real))
    ulps = int(os.environ.get(PERTURB_ULPS_ENV) or 0)
    if ulps > 0:
        out = _perturbed(out, ulps)
    return _as_given(out)


def log(x) -> np.ndarray | float:
    """Natural logarithm (−inf at 0, NaN below), the C library's."""
    return _as_given(_log(_real(x)))


def log10(x) -> np.ndarray | float:
    return _as_given(_log10(_real(x)))


def exp(x) -> np.ndarray | float:
    return _as_given(_exp(_real(x)))


def power(x, y) -> np.ndarray | float:
    """x ** y elementwise (the C library's pow; numpy's ``**`` dispatches by CPU)."""
    return _as_given(_pow(_real(x), _real(y)))


def wrap_angle(d) -> np.ndarray:
    """d mod 2π into [−π, π): the signed distance on the circle, in exact IEEE arithmetic (no
    exp and angle)."""
    two_pi = 2.0 * math.pi
    return np.mod(_real(d) + math.pi, two_pi) - math.pi


def norm(v) -> float:
    """Euclidean norm of a short vector, √(fsum v²)."""
    v = _real(v).ravel()
    return math.sqrt(math.fsum(v * v))


def fsum(v) -> float:
    return math.fsum(_real(v).ravel())


def line_fit(x, y, weights=None) -> tuple[float, float, float]:
    """Least-squares line y ≈ a x + b: (a, b, standard error of a).

    Closed form on centred, correctly rounded sums (no BLAS).  With ``weights`` w the sums are
    weighted (minimising Σ w (y − a x − b)²) and the error uses the weighted residual.  The
    standard error is NaN for two points or fewer."""
    x, y = _real(x).ravel(), _real(y).ravel()
    w = np.ones_like(x) if weights is None else _real(weights).ravel()
    n = len(x)
    if n < 2:
        return math.nan, math.nan, math.nan
    sw = math.fsum(w)
    xm, ym = math.fsum(w * x) / sw, math.fsum(w * y) / sw
    dx, dy = x - xm, y - ym
    sxx = math.fsum(w * dx * dx)
    if sxx == 0.0:
        return math.nan, math.nan, math.nan
    slope = math.fsum(w * dx * dy) / sxx
    intercept = ym - slope * xm
    if n <= 2:
        return slope, intercept, math.nan
    resid = dy - slope * dx
    s2 = math.fsum(w * resid * resid) / (n - 2)
    return slope, intercept, math.sqrt(s2 / sxx)


def matvec(M, v) -> np.ndarray:
    """M v for a 2-D M, as elementwise products summed along each row (no BLAS)."""
    return np.sum(_real(M) * _real(v)[None, :], axis=1)


def gram(d) -> np.ndarray:
    """dᵀ d for a 2-D d (n, m) -> (m, m), without BLAS."""
    d = _real(d)
    return np.sum(d[:, :, None] * d[:, None, :], axis=0)


def quadratic_form(g, C) -> float:
    """gᵀ C g as one correctly rounded sum."""
    g = _real(g)
    return math.fsum((g[:, None] * _real(C) * g[None, :]).ravel())


def log_slope(x, values) -> float:
    """The slope of ln(values) against ``x`` (usually ln ε) by :func:`line_fit`, over the
    positive values; NaN with fewer than two."""
    with np.errstate(divide="ignore", invalid="ignore"):
        y = log(values)
    ok = np.isfinite(y)
    return line_fit(_real(x)[ok], y[ok])[0] if ok.sum() >= 2 else math.nan
