"""A small Python API around the compiled kernels: validate, allocate, call, wrap.

Every function here is serial over its batch; :mod:`fractaliso_cli.execution` cuts large
batches into chunks and runs them on all cores.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from ..models.base import Model
from ..models.observable import Observable
from .codegen import kernels_for
from .lanes import lane_kernels_for, resolve_lanes, slp_vectorized

METHOD_IDS = {"RK45": 0, "DOP853": 1}
"""Method name (as in configs and scipy) -> the integer id the kernels take."""

STATUS_NAMES = {0: "ok", 1: "escaped", 2: "step_underflow", 3: "max_steps", 4: "zero_average", 5: "nonfinite_input", 6: "nonfinite_average"}  # noqa: E501 (4-6: set after the kernel, analysis/phase.py)

STATUS_TEXT = {1: "escaped the domain", 2: "hit a step-size underflow", 3: "hit the step limit",
               4: "had a zero Fourier average", 5: "started at a non-finite point",
               6: "had a non-finite Fourier average"}
"""What each failure status says in a run's summary (the trajectory ...)."""


def failures(status, names: dict[int, str] | None = None,
             unknown: str = "failed with status {}") -> str:
    """The non-zero statuses counted by name, e.g. "2 escaped the domain, 1 hit the step
    limit" ("" if none); ``names`` (default STATUS_TEXT) and ``unknown`` name each status."""
    names = STATUS_TEXT if names is None else names
    values, counts = np.unique(np.asarray(status).ravel(), return_counts=True)
    return ", ".join(f"{c} {names.get(int(v), unknown.format(int(v)))}"
                     for v, c in zip(values, counts) if v != 0)


def kernels(model: Model, observable: Observable | None = None) -> ModuleType:
    """The compiled kernel module specialised to ``model`` (and to an expression
    ``observable``; None or a state variable: the model's common module)."""
    return kernels_for(model.module, model.rhs_name, model.jac_name,
                       getattr(model, "cache_key", ""), observable)


def _observed(model: Model, observable: Observable | int
              ) -> tuple[ModuleType, int, Observable | None]:
    """(scalar kernel module, the kernels' ``obs`` index, the expression or None) for g, a
    state variable (an index or a variable :class:`Observable`) or an expression."""
    if isinstance(observable, Observable):
        if not observable.is_variable:
            return kernels(model, observable), 0, observable
        observable = observable.index
    return kernels(model), int(observable), None


def lane_kernels(model: Model, lanes: int, expression: Observable | None = None) -> ModuleType:
    """The compiled lane kernel module of ``model`` with ``lanes`` lanes (4 or 8), specialised
    to an ``expression`` observable like :func:`kernels`."""
    return lane_kernels_for(model.module, model.rhs_name, model.jac_name, lanes,
                            getattr(model, "cache_key", ""), expression)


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
        if self.method not in METHOD_IDS:
            raise ValueError(f"method must be one of {', '.join(METHOD_IDS)}, not {self.method!r}")
        if not (self.rtol > 0 and self.atol > 0):
            raise ValueError("rtol and atol must be positive")

    @property
    def method_id(self) -> int:
        return METHOD_IDS[self.method]


@dataclass
class FourierAverages:
    """Result of a batch of Fourier averages.

    ``average`` (m,) complex: (1/L) times the sum or integral over the window of length L;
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
    (:mod:`fractaliso_cli.models.observable`).  ``lanes``: "auto", 1 (the scalar kernels),
    4 or 8 trajectories in lockstep (see :func:`.lanes.resolve_lanes`); the results are
    bitwise the same for every choice.
    """
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    acc = np.zeros((m, 2))
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    p = np.ascontiguousarray(params, dtype=np.float64)
    r = float(radius or model.domain_radius)
    module, obs, expression = _observed(model, observable)
    n_lanes = resolve_lanes(lanes, m)
    if n_lanes > 1:
        with slp_vectorized():
            lane_kernels(model, n_lanes, expression).lane_fourier_batch(
                x0, np.zeros(m), np.full(m, float(integrator.first_step)), np.zeros((m, 2)), p,
                integrator.method_id, integrator.rtol, integrator.atol, float(t_end),
                float(t_window), float(omega), obs, r, int(integrator.max_steps),
                float(integrator.max_step), acc, status, nfev, state, np.zeros(m))
    else:
        module.ode_fourier_batch(
            x0, p, integrator.method_id, integrator.rtol, integrator.atol, float(t_end),
            float(t_window), float(omega), obs, r, int(integrator.max_steps),
            float(integrator.first_step), float(integrator.max_step), acc, status, nfev, state,
        )
    average = (acc[:, 0] + 1j * acc[:, 1]) / (t_end - t_window)
    return FourierAverages(average, status, nfev, state, n_lanes)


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
    module, obs, expression = _observed(model, observable)
    n_lanes = resolve_lanes(lanes, m)
    kernel = (lane_kernels(model, n_lanes, expression).lane_fourier_batch if n_lanes > 1
              else module.ode_fourier_resume_batch)
    with slp_vectorized() if n_lanes > 1 else nullcontext():
        kernel(
            np.ascontiguousarray(prev.state[ok]), np.ascontiguousarray(prev.t[ok]),
            np.ascontiguousarray(prev.h[ok]), np.ascontiguousarray(prev.acc[ok]),
            np.ascontiguousarray(params, dtype=np.float64), integrator.method_id,
            integrator.rtol, integrator.atol, float(t_end), float(t_window), float(omega),
            obs, float(radius or model.domain_radius), int(integrator.max_steps),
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
    module, obs, expression = _observed(model, observable)
    n_lanes = resolve_lanes(lanes, m)
    kernel = (lane_kernels(model, n_lanes, expression).lane_map_fourier_batch if n_lanes > 1
              else module.map_fourier_batch)
    with slp_vectorized() if n_lanes > 1 else nullcontext():
        kernel(x0, np.ascontiguousarray(params, dtype=np.float64), model.modulus_vector(),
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
    n_lanes = resolve_lanes(lanes, m)
    kernel = (lane_kernels(model, n_lanes).lane_sample_batch if n_lanes > 1
              else kernels(model).ode_sample_batch)
    with slp_vectorized() if n_lanes > 1 else nullcontext():
        kernel(x0, np.ascontiguousarray(params, dtype=np.float64), integrator.method_id,
               integrator.rtol, integrator.atol, times, float(radius or model.domain_radius),
               int(integrator.max_steps), float(integrator.first_step),
               float(integrator.max_step), out, status)
    return out, status


def section_crossings(model: Model, x0, params: np.ndarray, *, variable: int, level: float,
                      t_end: float, integrator: Integrator, max_crossings: int = 10_000):
    """Upward crossings of x[variable] = level: (times (k,), states (k, n), status)."""
    x0 = np.ascontiguousarray(np.asarray(x0, dtype=np.float64))
    out_t = np.empty(max_crossings)
    out_x = np.empty((max_crossings, model.dim))
    count, status = kernels(model).ode_section_crossings(
        x0, np.ascontiguousarray(params, dtype=np.float64), integrator.method_id,
        integrator.rtol, integrator.atol, float(t_end), int(variable), float(level),
        float(model.domain_radius), int(integrator.max_steps), out_t, out_x,
    )
    return out_t[:count], out_x[:count], int(status)


def map_orbit(model: Model, x0, params: np.ndarray, n_iter: int) -> np.ndarray:
    """The orbit x_0 .. x_{n_iter-1} of a map, shape (n_iter, n)."""
    out = np.empty((int(n_iter), model.dim))
    kernels(model).map_orbit(np.ascontiguousarray(x0, dtype=np.float64),
                             np.ascontiguousarray(params, dtype=np.float64),
                             model.modulus_vector(), int(n_iter), out)
    return out


def map_rotation_number(model: Model, x0, params: np.ndarray, *, variable: int,
                        n_transient: int, n_average: int):
    """Rotation number of x[variable] (weighted Birkhoff average) and the post-transient point."""
    nu, start = kernels(model).map_rotation_number(
        np.ascontiguousarray(x0, dtype=np.float64), np.ascontiguousarray(params, dtype=np.float64),
        model.modulus_vector(), int(variable), int(n_transient), int(n_average))
    return float(nu), start


@dataclass
class FtleBatch:
    """Largest finite-time Lyapunov exponents: ``ftle`` (m,), NaN where ``status`` != 0;
    ``lanes``: the lane count of the kernels used (1: scalar)."""

    ftle: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    final_state: np.ndarray
    lanes: int = 1


def ftle(model: Model, x0, params: np.ndarray, *, horizon: float,
         integrator: Integrator | None = None, radius: float | None = None,
         lanes="auto") -> FtleBatch:
    """log σ_max(M(T)) / T with M the fundamental matrix (ODE) or the Jacobian product (map).

    ``lanes`` as in :func:`ode_fourier_averages` (bitwise the same results)."""
    x0 = _as_batch(model, x0)
    m = x0.shape[0]
    out = np.empty(m)
    status = np.zeros(m, dtype=np.int64)
    nfev = np.zeros(m, dtype=np.int64)
    state = np.empty_like(x0)
    p = np.ascontiguousarray(params, dtype=np.float64)
    r = float(radius or model.domain_radius)
    n_lanes = resolve_lanes(lanes, m)
    if model.kind == "map":
        kernel = (lane_kernels(model, n_lanes).lane_map_ftle_batch if n_lanes > 1
                  else kernels(model).map_ftle_batch)
        with slp_vectorized() if n_lanes > 1 else nullcontext():
            kernel(x0, p, model.modulus_vector(), int(horizon), r, out, status, state)
        nfev[:] = int(horizon)
    else:
        integ = integrator or Integrator()
        kernel = (lane_kernels(model, n_lanes).lane_ftle_batch if n_lanes > 1
                  else kernels(model).ode_ftle_batch)
        with slp_vectorized() if n_lanes > 1 else nullcontext():
            kernel(x0, p, integ.method_id, integ.rtol, integ.atol, float(horizon), r,
                   int(integ.max_steps), float(integ.first_step), float(integ.max_step), out,
                   status, nfev, state)
    return FtleBatch(out, status, nfev, state, n_lanes)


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
    module, obs, expression = _observed(model, observable)
    n_lanes = resolve_lanes(lanes, m)
    kernel = (lane_kernels(model, n_lanes, expression).lane_adaptive_batch if n_lanes > 1
              else module.ode_adaptive_batch)
    with slp_vectorized() if n_lanes > 1 else nullcontext():
        kernel(
            x0, np.ascontiguousarray(params, dtype=np.float64), integrator.method_id,
            integrator.rtol, integrator.atol, float(period), float(t_min), float(t_max),
            float(tol), int(settle), float(omega), obs,
            float(radius or model.domain_radius), int(integrator.max_steps),
            float(integrator.first_step), float(integrator.max_step), acc, status, nfev, state,
            horizon, converged)
    average = (acc[:, 0] + 1j * acc[:, 1]) / period
    return AdaptiveAverages(average, status, nfev, state, n_lanes, horizon=horizon,
                            converged=converged)
