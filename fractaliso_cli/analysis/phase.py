"""The asymptotic phase Θ(x) as the argument of a Fourier average (Sec. II.C, Appendix C).

ODEs: Θ(x) = ∠ ∫_{t_w}^{T} g(φ(t, x)) e^{-i ω0 t} dt  with t_w = 0 (eq. Fourier_av) or
t_w = T − 2π/ω0 (the last-period average of Appendix C).  Maps: Θ(x) = ∠ Σ_{t=t_w}^{T}
g(x_t) e^{-i ω0 t} (eq. Fourier_av2).  Θ is returned in [0, 2π), NaN where the trajectory
failed or escaped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator

# statuses set after the kernel, so that every NaN phase has a reason
from ..integrate.status import NONFINITE_AVERAGE, NONFINITE_INPUT, ZERO_AVERAGE
from ..models.base import Model
from ..models.observable import Observable

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PhaseProblem:
    """Everything needed to compute Θ for any batch of initial conditions (picklable).

    ``observable``: g, an :class:`Observable` (an int is taken as that state variable)."""

    model: Model
    params: tuple[float, ...]
    omega0: float
    observable: Observable | int
    horizon: float
    window: Literal["full", "last_period"]
    integrator: Integrator
    radius: float
    adaptive: bool = False  # stop each trajectory once its per-period phase has settled
    settle_tol: float = 1e-8  # rad, between successive per-period estimates
    settle_periods: int = 2
    min_horizon: float = 0.0
    lanes: int | str = "auto"  # trajectories in lockstep: "auto", 1 (scalar), 4 or 8

    def __post_init__(self):
        if not isinstance(self.observable, Observable):
            index = int(self.observable)
            object.__setattr__(self, "observable",
                               Observable(text=self.model.variables[index], index=index))

    @property
    def window_start(self) -> float:
        if self.window == "full":
            return 0.0
        start = self.horizon - TWO_PI / self.omega0
        if self.model.kind == "map":
            return float(max(0, math.floor(start)))
        return max(0.0, start)


@dataclass
class PhaseChunk:
    phase: np.ndarray  # (m,) radians in [0, 2π) or NaN
    status: np.ndarray  # (m,) int8
    nfev: np.ndarray  # (m,) int64
    horizon: np.ndarray  # (m,) horizon used
    converged: np.ndarray  # (m,) int8: 1 settled, 0 not settled by T_max, -1 fixed horizon
    lanes: np.ndarray | None = None  # (m,) int8: lane count of the kernel that ran the row


def phase_from_average(average: np.ndarray, status: np.ndarray) -> np.ndarray:
    """∠average in [0, 2π), NaN where status != 0 or the average vanishes."""
    theta = np.mod(portable.angle(average), TWO_PI)
    bad = (status != 0) | (np.abs(average) == 0) | ~np.isfinite(average)
    theta[bad] = np.nan
    return theta




def phase_status(average: np.ndarray, status: np.ndarray, x0: np.ndarray | None = None
                 ) -> np.ndarray:
    """The kernel's status with the reasons of the remaining NaN phases added: a zero or
    non-finite average, or a non-finite initial condition (status 0 only is changed)."""
    out = np.array(status, copy=True)
    ok = out == 0
    out[ok & ~np.isfinite(average)] = NONFINITE_AVERAGE
    out[ok & (average == 0)] = ZERO_AVERAGE
    if x0 is not None:
        bad = ~np.isfinite(np.atleast_2d(x0)).all(axis=1)
        out[bad] = NONFINITE_INPUT
    return out


def compute_phases(problem: PhaseProblem, x0: np.ndarray) -> PhaseChunk:
    """Θ for each row of x0 (serial; the execution layer parallelises over chunks)."""
    params = np.asarray(problem.params, dtype=np.float64)
    m = np.atleast_2d(x0).shape[0]
    if problem.adaptive:
        res = api.ode_adaptive_averages(problem.model, x0, params, omega=problem.omega0,
                                        observable=problem.observable,
                                        t_min=problem.min_horizon, t_max=problem.horizon,
                                        tol=problem.settle_tol, settle=problem.settle_periods,
                                        integrator=problem.integrator, radius=problem.radius,
                                        lanes=problem.lanes)
        status = phase_status(res.average, res.status, x0)
        return PhaseChunk(phase_from_average(res.average, status), status.astype(np.int8),
                          res.nfev, res.horizon, res.converged.astype(np.int8),
                          np.full(m, res.lanes, dtype=np.int8))
    if problem.model.kind == "map":
        res = api.map_fourier_averages(problem.model, x0, params, omega=problem.omega0,
                                       observable=problem.observable,
                                       n_iter=int(problem.horizon),
                                       n_window=int(problem.window_start), radius=problem.radius,
                                       lanes=problem.lanes)
    else:
        res = api.ode_fourier_averages(problem.model, x0, params, omega=problem.omega0,
                                       observable=problem.observable, t_end=problem.horizon,
                                       t_window=problem.window_start,
                                       integrator=problem.integrator, radius=problem.radius,
                                       lanes=problem.lanes)
    status = phase_status(res.average, res.status, x0)
    return PhaseChunk(phase_from_average(res.average, status), status.astype(np.int8),
                      res.nfev, np.full(m, problem.horizon), np.full(m, -1, dtype=np.int8),
                      np.full(m, res.lanes, dtype=np.int8))


def geodesic_distance(a, b):
    """Distance on the circle, min(|a − b| mod 2π, 2π − that), eq. (geo_dist)."""
    d = np.mod(np.abs(np.asarray(a) - np.asarray(b)), TWO_PI)
    return np.minimum(d, TWO_PI - d)
