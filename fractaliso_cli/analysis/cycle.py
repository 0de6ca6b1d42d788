"""Limit cycles of ODEs and invariant circles of maps: period, frequency, ranges, phase points.

ODEs: after a transient, successive upward crossings of a Poincaré section x[v] = level are
located to round-off (see ``ode_section_crossings``).  A bursting cycle crosses the section
once per spike, so the period is the time to the first crossing whose state returns to the
first one (relative to the cycle's range); averaging over several returns gives T0.

Maps: the rotation number of the angle variable by a weighted Birkhoff average, ω0 = 2π ν0.

Points on the cycle are parametrised by the asymptotic phase (Sec. II.A):
x^γ(θ) = φ((θ − θ_c)/ω0 mod T0, x_c), where θ_c is the phase of the cycle point x_c given by
the Fourier average of the chosen observable over one period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import portable
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model
from ..models.observable import Observable
from .floquet import Floquet, FloquetFailed, birkhoff_weights, circle_floquet, floquet

TWO_PI = 2.0 * math.pi


class CycleNotFound(RuntimeError):
    """No attracting cycle was found from the given start (message says why)."""


@dataclass
class CycleResult:
    """A limit cycle (ODE) or invariant circle (map).

    ``period`` T0 (iterations per turn 1/ν0 for maps), ``omega0`` = 2π/T0, ``point`` a state on
    the cycle, ``ranges`` (n, 2) min and max of every variable on the cycle,
    ``phases`` (k,) and ``points`` (k, n): states of phase θ_k = 2πk/k_total, ``phase_of_point``
    θ_c, ``returns`` the number of periods averaged, ``return_error`` the relative distance of
    the last return to the first crossing (a measure of convergence onto the cycle);
    ``floquet``: the cycle's Floquet multipliers from ``point``, or a map's circle's per
    iteration (:mod:`.floquet`; when asked for).
    """

    period: float
    omega0: float
    point: np.ndarray
    ranges: np.ndarray
    phases: np.ndarray
    points: np.ndarray
    phase_of_point: float
    returns: int
    return_error: float
    floquet: Floquet | None = None


def _cycle_phase_of(model, params, point, period, omega, observable, integrator, samples):
    """Phase θ_c of a cycle point, and states sampled over one period from it."""
    avg = api.ode_fourier_averages(model, point[None, :], params, omega=omega,
                                   observable=observable, t_end=period, t_window=0.0,
                                   integrator=integrator)
    theta_c = float(portable.angle(avg.average[0]) % TWO_PI)
    times = np.linspace(0.0, period, samples, endpoint=False)
    states, _ = api.sample_trajectories(model, point[None, :], params, times,
                                        integrator=integrator)
    return theta_c, states[0]


@dataclass
class CycleSample:
    """States sampled on a cycle: ``points`` (k, n) at phases ``phases`` (k,) = ω0 t from the
    first point (ODE: uniform in time over one period T0; map: successive iterates), with
    ``period`` T0 and ``omega0`` = 2π/T0 measured on the cycle, and the weights of an average
    over the cycle."""

    period: float
    omega0: float
    phases: np.ndarray
    points: np.ndarray
    weights: np.ndarray | None = None  # quadrature weights summing to 1 (None: uniform)


@dataclass
class _Return:
    """A measured return to the first section crossing: T0, the crossing state, how many
    periods were averaged and the relative distance of the last return."""

    period: float
    point: np.ndarray
    turns: int
    error: float


def _ode_return(model, params, start, period_guess, integrator, transient_periods, returns,
                section_variable, return_tol) -> _Return:
    """T0 from the upward crossings of a section after a transient (module docstring)."""
    t_transient = transient_periods * period_guess
    states, status = api.sample_trajectories(model, start[None, :], params,
                                             [t_transient], integrator=integrator)
    if status[0] != 0:
        raise CycleNotFound(f"the trajectory from {start.tolist()} failed during the transient "
                            f"({api.STATUS_NAMES[int(status[0])]})")
    x_c = states[0, 0]
    # Section level: the middle of the section variable's range over a few guessed periods.
    probe_t = np.linspace(0.0, 3.0 * period_guess, 20_000)
    probe, _ = api.sample_trajectories(model, x_c[None, :], params, probe_t,
                                       integrator=integrator)
    lo = probe[0].min(axis=0)
    hi = probe[0].max(axis=0)
    level = 0.5 * (lo[section_variable] + hi[section_variable])
    scale = np.where(hi > lo, hi - lo, 1.0)
    t_cross, x_cross, status = api.section_crossings(
        model, x_c, params, variable=section_variable, level=level,
        t_end=(returns + 2.5) * period_guess * 1.5, integrator=integrator)
    if len(t_cross) < 2:
        raise CycleNotFound(f"fewer than two crossings of {model.variables[section_variable]} = "
                            f"{level:g} after the transient: no oscillation found")
    dist = np.max(np.abs(x_cross[1:] - x_cross[0]) / scale, axis=1)
    close = np.flatnonzero(dist < max(return_tol, 1e3 * integrator.rtol)) + 1
    if len(close) == 0:
        raise CycleNotFound(
            f"no return to the first section crossing within {1.5 * (returns + 2.5):.1f} guessed "
            f"periods (closest relative distance {dist.min():.2e}); the orbit may not be "
            f"periodic or the period guess is far off")
    per_turn = int(close[0])
    turns = min(returns, (len(t_cross) - 1) // per_turn)
    last = turns * per_turn
    return _Return(float((t_cross[last] - t_cross[0]) / turns), x_cross[0], turns,
                   float(dist[last - 1]))


def ode_cycle(model: Model, params: np.ndarray, start: np.ndarray, *, period_guess: float,
              observable: Observable | int, integrator: Integrator,
              transient_periods: float = 100.0,
              returns: int = 5, n_points: int = 1000, range_samples: int = 200_000,
              section_variable: int = 0, return_tol: float = 1e-6,
              with_floquet: bool = False) -> CycleResult:
    """Find the attracting cycle reached from ``start``.

    Integrates ``transient_periods`` × ``period_guess``, then measures ``returns`` periods;
    ``with_floquet``: also the Floquet multipliers (the variational system over one period).
    Raises CycleNotFound if no return to the first crossing is found.
    """
    params = np.asarray(params, dtype=np.float64)
    start = np.asarray(start, dtype=np.float64)
    ret = _ode_return(model, params, start, period_guess, integrator, transient_periods,
                      returns, section_variable, return_tol)
    period, point = ret.period, ret.point
    omega0 = TWO_PI / period
    theta_c, cyc = _cycle_phase_of(model, params, point, period, omega0, observable,
                                   integrator, range_samples)
    ranges = np.column_stack([cyc.min(axis=0), cyc.max(axis=0)])
    phases = TWO_PI * np.arange(n_points) / n_points
    times = np.sort(((phases - theta_c) % TWO_PI) / omega0)
    order = np.argsort(((phases - theta_c) % TWO_PI) / omega0)
    sampled, _ = api.sample_trajectories(model, point[None, :], params, times,
                                         integrator=integrator)
    points = np.empty((n_points, model.dim))
    points[order] = sampled[0]
    multipliers = None
    if with_floquet:
        try:
            multipliers = floquet(model, params, point, period, integrator)
        except FloquetFailed as exc:
            raise CycleNotFound(str(exc)) from None
    return CycleResult(period, omega0, point, ranges, phases, points, theta_c, ret.turns,
                       ret.error, multipliers)


def ode_cycle_sample(model: Model, params: np.ndarray, start: np.ndarray, *,
                     period_guess: float, integrator: Integrator,
                     transient_periods: float = 100.0, section_variable: int = 0,
                     n_points: int = 1024, return_tol: float = 1e-6) -> CycleSample:
    """``n_points`` states uniform in time over one period of the cycle reached from
    ``start`` (T0 from one return, as :func:`ode_cycle` measures it, without an
    observable).  Raises CycleNotFound like :func:`ode_cycle`."""
    params = np.asarray(params, dtype=np.float64)
    start = np.asarray(start, dtype=np.float64)
    ret = _ode_return(model, params, start, period_guess, integrator, transient_periods, 1,
                      section_variable, return_tol)
    times = ret.period * np.arange(n_points) / n_points
    states, status = api.sample_trajectories(model, ret.point[None, :], params, times,
                                             integrator=integrator)
    if status[0] != 0:
        raise CycleNotFound(f"the trajectory along the cycle failed "
                            f"({api.STATUS_NAMES[int(status[0])]})")
    return CycleSample(ret.period, TWO_PI / ret.period, TWO_PI * np.arange(n_points) / n_points,
                       states[0])


def map_circle(model: Model, params: np.ndarray, start: np.ndarray, *,
               observable: Observable | int,
               angle_variable: int, n_transient: int = 100_000, n_average: int = 1_000_000,
               n_points: int = 1000, with_floquet: bool = False) -> CycleResult:
    """The attracting invariant circle of a map and its rotation number; ``with_floquet``:
    also its multipliers per iteration (:func:`.floquet.circle_floquet`)."""
    params = np.asarray(params, dtype=np.float64)
    nu, x_c = _rotation(model, params, start, angle_variable, n_transient, n_average)
    omega0 = TWO_PI * nu
    orbit = api.map_orbit(model, x_c, params, max(n_points, 20_000))
    avg = api.map_fourier_averages(model, x_c[None, :], params, omega=omega0,
                                   observable=observable, n_iter=n_average // 10)
    theta_c = float(portable.angle(avg.average[0]) % TWO_PI)
    ranges = np.column_stack([orbit.min(axis=0), orbit.max(axis=0)])
    # Orbit point t has phase θ_c + t ω0; keep the points nearest the requested phases.
    orbit_phase = (theta_c + omega0 * np.arange(len(orbit))) % TWO_PI
    phases = TWO_PI * np.arange(n_points) / n_points
    order = np.argsort(orbit_phase)
    idx = np.searchsorted(orbit_phase[order], phases).clip(0, len(orbit) - 1)
    points = orbit[order][idx]
    multipliers = circle_floquet(model, params, orbit) if with_floquet else None
    return CycleResult(1.0 / nu, omega0, x_c, ranges, orbit_phase[order][idx], points, theta_c,
                       n_average, 0.0, multipliers)


def _rotation(model, params, start, angle_variable, n_transient, n_average):
    """The rotation number ν0 in [0, 1) of the angle and a point on the circle."""
    nu, x_c = api.map_rotation_number(model, start, params, variable=angle_variable,
                                      n_transient=n_transient, n_average=n_average)
    if not math.isfinite(nu) or nu == 0.0:
        raise CycleNotFound(f"rotation number is {nu}: no invariant circle found")
    return nu % 1.0, x_c


def map_cycle_sample(model: Model, params: np.ndarray, start: np.ndarray, *,
                     angle_variable: int, n_transient: int = 100_000,
                     n_average: int = 1_000_000, n_points: int = 20_000) -> CycleSample:
    """``n_points`` successive iterates on the invariant circle reached from ``start``, at
    phases ω0 t with ω0 = 2π ν0, weighted by :func:`birkhoff_weights` (a periodic orbit is
    sampled the same way).  Raises CycleNotFound like :func:`map_circle`."""
    params = np.asarray(params, dtype=np.float64)
    nu, x_c = _rotation(model, params, start, angle_variable, n_transient, n_average)
    omega0 = TWO_PI * nu
    phases = (omega0 * np.arange(n_points)) % TWO_PI
    return CycleSample(1.0 / nu, omega0, phases, api.map_orbit(model, x_c, params, n_points),
                       birkhoff_weights(n_points))
