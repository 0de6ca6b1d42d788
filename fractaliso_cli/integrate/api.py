"""A small Python API around the compiled kernels: validate, allocate, call, wrap.

Every function here is serial over its batch; :mod:`fractaliso_cli.execution` cuts large
batches into chunks and runs them on all cores.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .. import portable
from ..models.base import Model
from ..models.observable import Observable
from . import warmup
from .codegen import kernels_for
from .lanes import auto_lanes, resolve_lanes, slp_vectorized
from .status import STATUS_NAMES, STATUS_TEXT  # noqa: F401  (re-exported)
from .tableaus import METHODS

MAP_METHOD = "RK45"
"""The method named in a map's kernel module (maps use none; one module serves them all)."""


def failures(status, names: dict[int, str] | None = None,
             unknown: str = "failed with status {}") -> str:
    """The non-zero statuses counted by name, e.g. "2 escaped the domain, 1 hit the step
    limit" ("" if none); ``names`` (default STATUS_TEXT) and ``unknown`` name each status."""
    names = STATUS_TEXT if names is None else names
    values, counts = np.unique(np.asarray(status).ravel(), return_counts=True)
    return ", ".join(f"{c} {names.get(int(v), unknown.format(int(v)))}"
                     for v, c in zip(values, counts) if v != 0)


def kernels(model: Model, method: str = "DOP853", lanes: int = 1,
            observable: Observable | None = None) -> ModuleType:
    """The compiled kernel module of ``model`` for one Runge–Kutta ``method`` and lane count,
    specialised to an expression ``observable`` (None or a state variable: the model's common
    module)."""
    return kernels_for(model.module, model.rhs_name, model.jac_name,
                       getattr(model, "cache_key", ""), observable, method, lanes,
                       getattr(model, "error_dim", 0))


def _observed(observable: Observable | int,
              several: bool = True) -> tuple[int, Observable | None]:
    """(the kernels' ``obs`` index, the expression or None) for g, a state variable (an index
    or a variable :class:`Observable`) or an expression; ``several``: whether the kernel
    accumulates an observable of several values (only the fixed-horizon Fourier average)."""
    if isinstance(observable, Observable) and observable.count > 1 and not several:
        raise ValueError(f"an observable of {observable.count} values is only for "
                         "ode_fourier_averages")
    if isinstance(observable, Observable):
        if not observable.is_variable:
            return 0, observable
        observable = observable.index
    return int(observable), None


def _call(kernel, lanes: int, *args):
    """``kernel(*args)``, compiled (on its first call) with the SLP vectorizer when it runs
    several lanes."""
    with slp_vectorized() if lanes > 1 else nullcontext():
        return kernel(*args)


def _run(model: Model, method: str, lanes, name: str, expression: Observable | None,
         *args) -> int:
    """Run kernel ``name`` of the batch's module (the lane count of :func:`resolve_lanes`
    for the rows of ``args[0]``) on ``args``; returns the lane count it ran.  With "auto"
    lanes whose kernel is not compiled yet, the one-lane kernel runs the batch (bitwise the
    same numbers) while a background process compiles the lanes (:mod:`.warmup`)."""
    n_lanes = resolve_lanes(lanes, len(args[0]))
    kernel = getattr(kernels(model, method, n_lanes, expression), name)
    if n_lanes > 1 and auto_lanes(lanes) and not warmup.ready(kernel):
        one = getattr(kernels(model, method, 1, expression), name)
        warmup.compile_behind(kernel, one, args, f"{model.name} ({method}, {n_lanes} lanes)",
                              (model, method, n_lanes, expression, name))
        kernel, n_lanes = one, 1
    _call(kernel, n_lanes, *args)
    return n_lanes


@dataclass(frozen=True)
class Integrator:
    """Settings of the adaptive Runge–Kutta integration.

    ``max_steps`` bounds accepted plus rejected steps per trajectory; ``first_step`` = 0 lets
    Hairer's heuristic choose; ``max_step`` = inf leaves the step unbounded.
    """

    method: str = "DOP853"
    rtol: float = 1e-9
    atol: float = 1e-300
    max_steps: int = 50_000_000
    first_step: float = 0.0
    max_step: float = np.inf

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, not {self.method!r}")
        if not (self.rtol > 0 and self.atol > 0):
            raise ValueError("rtol and atol must be positive")


@dataclass
class FourierAverages:
    """Result of a batch of Fourier averages.

    ``average`` (m,) complex: (1/L) times the sum or integral over the window of length L
    ((m, count) for an observable of several values, each averaged on the same steps);
    ``status`` (m,) int (see STATUS_NAMES); ``nfev`` (m,) RHS (or map) evaluations;
    ``final_state`` (m, n); ``lanes``: the lane count of the kernels used (1: scalar).
    """

    average: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    final_state: np.ndarray
    lanes: int = 1


def _as_batch(model: Model, x0) -> np.ndarray:
    x0 = np.ascontiguousarray(np.atleast_2d(np.asarray(x0, dtype=np.float64)))
    if x0.shape[1] != model.dim:
        raise ValueError(f"initial conditions have {x0.shape[1]} columns, model '{model.name}' "
                         f"has {model.dim} variables")
    return x0


def ode_fourier_averages(model: Model, x0, params: np.ndarray, *, omega: float,
                         observable: Observable | int,
                         t_end: float, t_window: float, integrator: Integrator,
                         radius: float | None = None, lanes="auto") -> FourierAverages:
    """(1/(t_end - t_window)) ∫_{t_window}^{t_end} g(φ(t, x0)) e^{-i omega t} dt for each x0.

    The paper's eq. (Fourier_av) over [0, T] (``t_window`` = 0) or its last-period variant of
    Appendix C (``t_window`` = T - T0), with g = x[observable] or an expression
    (:mod:`fractaliso_cli.models.observable`; one of several values, ``count``, gives each
    one's average on the same steps).  ``lanes``: "auto", 1 (the scalar kernels),
    4 or 8 trajectories in lockstep (see :func:`.lanes.resolve_lanes`); the results are
    bitwise the same for every choice.
    """
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    obs, expression = _observed(observable)
    count = expression.count if expression is not None else 1
    acc = np.zeros((m, 2 * count))
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    n_lanes = _run(model, integrator.method, lanes, "fourier_batch", expression,
                   x0, np.zeros(m), np.full(m, float(integrator.first_step)),
                   np.zeros((m, 2 * count)),
                   np.ascontiguousarray(params, dtype=np.float64), integrator.rtol, integrator.atol,
                   float(t_end), float(t_window), float(omega), obs,
                   float(radius or model.domain_radius), int(integrator.max_steps),
                   float(integrator.max_step), acc, status, nfev, state, np.zeros(m))
    average = (acc[:, 0::2] + 1j * acc[:, 1::2]) / (t_end - t_window)
    return FourierAverages(average[:, 0] if count == 1 else average, status, nfev, state,
                           n_lanes)


@dataclass
class FourierContinuation:
    """Where a batch of Fourier integrals stopped, so that it can be continued: the time
    ``t`` (m,), ``state`` (m, n), step proposal ``h`` (m,), the un-normalised quadrature
    ``acc`` (m, 2) = ∫ g e^{-iωt} dt over the window so far, ``status`` and ``nfev`` (m,);
    ``lanes``: the lane count of the kernels of the last call (1: scalar)."""

    t: np.ndarray
    state: np.ndarray
    h: np.ndarray
    acc: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    lanes: int = 1

    @classmethod
    def start(cls, x0, first_step: float = 0.0) -> FourierContinuation:
        """Trajectories not yet begun: t = 0 at x0, nothing accumulated, the first step
        ``first_step`` (0: Hairer's heuristic chooses it)."""
        x0 = np.ascontiguousarray(np.atleast_2d(np.asarray(x0, dtype=np.float64)))
        m = x0.shape[0]
        return cls(np.zeros(m), x0.copy(), np.full(m, float(first_step)), np.zeros((m, 2)),
                   np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64))


def ode_fourier_continue(model: Model, prev: FourierContinuation, params: np.ndarray, *,
                         omega: float, observable: Observable | int, t_end: float,
                         t_window: float, integrator: Integrator, radius: float | None = None,
                         lanes="auto") -> FourierContinuation:
    """Continue every trajectory of ``prev`` that is still OK to t_end, adding the Fourier
    quadrature over [max(t, t_window), t_end] to what it holds.

    For one window [t_window, t_end] the average is acc / (t_end - t_window), the same (to the
    integrator's tolerance) as :func:`ode_fourier_averages` from the start.  A window that
    begins before ``prev.t`` with nothing accumulated since cannot be continued: the caller
    restarts those rows from t = 0.  ``integrator.max_steps`` bounds the steps of this call.
    ``lanes`` as in :func:`ode_fourier_averages` (bitwise the same results).
    """
    ok = prev.status == 0
    out = FourierContinuation(prev.t.copy(), prev.state.copy(), prev.h.copy(), prev.acc.copy(),
                              prev.status.copy(), prev.nfev.copy())
    if not np.any(ok):
        return out
    m = int(ok.sum())
    acc = np.zeros((m, 2))
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty((m, model.dim))
    h = np.zeros(m)
    obs, expression = _observed(observable, several=False)
    n_lanes = _run(model, integrator.method, lanes, "fourier_batch", expression,
                   np.ascontiguousarray(prev.state[ok]), np.ascontiguousarray(prev.t[ok]),
                   np.ascontiguousarray(prev.h[ok]), np.ascontiguousarray(prev.acc[ok]),
                   np.ascontiguousarray(params, dtype=np.float64), integrator.rtol, integrator.atol,
                   float(t_end), float(t_window), float(omega), obs,
                   float(radius or model.domain_radius), int(integrator.max_steps),
                   float(integrator.max_step), acc, status, nfev, state, h)
    out.t[ok] = np.where(status == 0, t_end, np.nan)
    out.state[ok], out.h[ok], out.acc[ok], out.status[ok] = state, h, acc, status
    out.nfev[ok] += nfev
    out.lanes = n_lanes
    return out


def map_fourier_averages(model: Model, x0, params: np.ndarray, *, omega: float,
                         observable: Observable | int, n_iter: int, n_window: int = 0,
                         radius: float | None = None, lanes="auto") -> FourierAverages:
    """(1/(n_iter - n_window + 1)) Σ_{t=n_window}^{n_iter} g(x_t) e^{-i omega t}.

    The paper's eq. (Fourier_av2), which divides by T instead (immaterial for the angle).
    ``lanes`` as in :func:`ode_fourier_averages` (bitwise the same results).
    """
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    acc = np.zeros((m, 2))
    status = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    obs, expression = _observed(observable, several=False)
    n_lanes = _run(model, MAP_METHOD, lanes, "map_fourier_batch", expression,
                   x0, np.ascontiguousarray(params, dtype=np.float64), model.modulus_vector(),
                   int(n_iter), int(n_window), float(omega), obs,
                   float(radius or model.domain_radius), acc, status, state)
    average = (acc[:, 0] + 1j * acc[:, 1]) / (n_iter - n_window + 1)
    nfev = np.full(m, n_iter, dtype=np.int64)
    return FourierAverages(average, status, nfev, state, n_lanes)


def sample_trajectories(model: Model, x0, params: np.ndarray, times, *,
                        integrator: Integrator, radius: float | None = None, lanes="auto"):
    """States at the given increasing times; returns (states (m, nt, n), status (m,)).
    ``lanes`` as in :func:`ode_fourier_averages` (bitwise the same results; "auto" runs a
    single trajectory on the scalar kernels)."""
    x0 = _as_batch(model, x0)
    times = np.ascontiguousarray(times, dtype=np.float64)
    if times.ndim != 1 or len(times) == 0 or np.any(np.diff(times) < 0) or times[0] < 0:
        raise ValueError("times must be a non-empty increasing sequence of non-negative values")
    m = x0.shape[0]
    out = np.empty((m, len(times), model.dim))
    status = np.zeros(m, dtype=np.int64)
    _run(model, integrator.method, lanes, "sample_batch", None,
         x0, np.ascontiguousarray(params, dtype=np.float64), integrator.rtol,
         integrator.atol, times, float(radius or model.domain_radius),
         int(integrator.max_steps), float(integrator.first_step), float(integrator.max_step),
         out, status)
    return out, status


def section_crossings(model: Model, x0, params: np.ndarray, *, variable: int, level: float,
                      t_end: float, integrator: Integrator, max_crossings: int = 10_000):
    """Upward crossings of x[variable] = level: (times (k,), states (k, n), status)."""
    x0 = np.ascontiguousarray(np.asarray(x0, dtype=np.float64))
    out_t = np.empty(max_crossings)
    out_x = np.empty((max_crossings, model.dim))
    count, status = kernels(model, integrator.method).section_crossings(
        x0, np.ascontiguousarray(params, dtype=np.float64),
        integrator.rtol, integrator.atol, float(t_end), int(variable), float(level),
        float(model.domain_radius), int(integrator.max_steps), out_t, out_x,
    )
    return out_t[:count], out_x[:count], int(status)


def map_orbit(model: Model, x0, params: np.ndarray, n_iter: int) -> np.ndarray:
    """The orbit x_0 .. x_{n_iter-1} of a map, shape (n_iter, n)."""
    out = np.empty((int(n_iter), model.dim))
    kernels(model, MAP_METHOD).map_orbit(np.ascontiguousarray(x0, dtype=np.float64),
                             np.ascontiguousarray(params, dtype=np.float64),
                             model.modulus_vector(), int(n_iter), out)
    return out


def map_rotation_number(model: Model, x0, params: np.ndarray, *, variable: int,
                        n_transient: int, n_average: int):
    """Rotation number of x[variable] (weighted Birkhoff average) and the post-transient point."""
    nu, start = kernels(model, MAP_METHOD).map_rotation_number(
        np.ascontiguousarray(x0, dtype=np.float64), np.ascontiguousarray(params, dtype=np.float64),
        model.modulus_vector(), int(variable), int(n_transient), int(n_average))
    return float(nu), start


@dataclass
class FtleBatch:
    """Largest finite-time Lyapunov exponents: ``ftle`` (m,), NaN where ``status`` != 0;
    ``lanes``: the lane count of the kernels used (1: scalar); with ``matrix=True`` (ODEs)
    also the fundamental matrix M(T) (m, n, n) of each row."""

    ftle: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    final_state: np.ndarray
    lanes: int = 1
    matrix: np.ndarray | None = None


def ftle(model: Model, x0, params: np.ndarray, *, horizon: float,
         integrator: Integrator | None = None, radius: float | None = None,
         lanes="auto", matrix: bool = False) -> FtleBatch:
    """log σ_max(M(T)) / T with M the fundamental matrix (ODE) or the Jacobian product (map).

    ``lanes`` as in :func:`ode_fourier_averages` (bitwise the same results); ``matrix``: also
    return M(T) of an ODE (M' = J(φ(t, x)) M, M(0) = I; it overflows to inf beyond 1e308)."""
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    out = np.empty(m)
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    p = np.ascontiguousarray(params, dtype=np.float64)
    r = float(radius or model.domain_radius)
    fundamental = None
    if model.kind == "map":
        if matrix:
            raise ValueError("matrix=True is for ODEs (a map's Jacobian product: map_ftle)")
        n_lanes = _run(model, MAP_METHOD, lanes, "map_ftle_batch", None,
                       x0, p, model.modulus_vector(), int(horizon), r, out, status, state)
        nfev[:] = int(horizon)
    else:
        integ = integrator or Integrator()
        rows = m if matrix else 0
        scaled = np.zeros((rows, model.dim, model.dim))
        log_scale = np.zeros(rows)
        n_lanes = _run(model, integ.method, lanes, "ftle_batch", None,
                       x0, p, integ.rtol, integ.atol, float(horizon), r, int(integ.max_steps),
                       float(integ.first_step), float(integ.max_step), out, status, nfev, state,
                       scaled, log_scale)
        if matrix:
            fundamental = scaled * portable.exp(log_scale)[:, None, None]
    return FtleBatch(out, status, nfev, state, n_lanes, fundamental)


@dataclass
class AdaptiveAverages(FourierAverages):
    """FourierAverages of the last period, plus the horizon used and whether it settled."""

    horizon: np.ndarray = None
    converged: np.ndarray = None


def ode_adaptive_averages(model: Model, x0, params: np.ndarray, *, omega: float,
                          observable: Observable | int, t_min: float, t_max: float, tol: float,
                          settle: int, integrator: Integrator,
                          radius: float | None = None, lanes="auto") -> AdaptiveAverages:
    """Last-period averages, each trajectory stopped once its per-period phase has settled to
    ``tol`` for ``settle`` successive periods (and t >= t_min), else at t_max.  ``lanes`` as
    in :func:`ode_fourier_averages` (bitwise the same results; a point outside the domain at
    the start has a zero average)."""
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    acc = np.zeros((m, 2))
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    horizon = np.zeros(m)
    converged = np.zeros(m, dtype=np.int64)
    period = 2.0 * np.pi / omega
    obs, expression = _observed(observable, several=False)
    n_lanes = _run(model, integrator.method, lanes, "adaptive_batch", expression,
                   x0, np.ascontiguousarray(params, dtype=np.float64), integrator.rtol,
                   integrator.atol, float(period), float(t_min), float(t_max), float(tol),
                   int(settle), float(omega), obs, float(radius or model.domain_radius),
                   int(integrator.max_steps), float(integrator.first_step),
                   float(integrator.max_step), acc, status, nfev, state, horizon, converged)
    average = (acc[:, 0] + 1j * acc[:, 1]) / period
    return AdaptiveAverages(average, status, nfev, state, n_lanes, horizon=horizon,
                            converged=converged)
