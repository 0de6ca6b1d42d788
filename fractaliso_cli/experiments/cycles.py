"""Config → the cycle: its start, ω0 as configured, the cycle search and a cheap sample of it."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.cycle import (
    CycleNotFound,
    CycleResult,
    CycleSample,
    map_circle,
    map_cycle_sample,
    ode_cycle,
    ode_cycle_sample,
)
from ..config import Config, ConfigError
from ..config.checks import cycle_start_point
from ..integrate.api import STATUS_NAMES, Integrator, sample_trajectories
from ..models import Model
from ..models.observable import Observable, configured_observable

TWO_PI = 2.0 * math.pi


def observable_of_config(cfg: Config, model: Model) -> Observable:
    """g of cfg: phase.observable, else the model's (a variable or an expression)."""
    return configured_observable(model, cfg.phase.observable)


def configured_omega0(cfg: Config, model: Model) -> tuple[float | None, str]:
    """ω0 of cfg without the cycle, and where it comes from ('paper', 'model.omega0' for a
    user-defined model's, 'config'); (None, 'computed') when it is the cycle's."""
    ph = cfg.phase
    if ph.omega0 == "paper":
        if not math.isfinite(model.omega0_paper):
            raise ConfigError("phase.omega0", f"model '{model.name}' has no paper value of "
                              "omega0: give \"computed\" (from the cycle) or a number")
        # a user-defined model's omega0 is the config's (model.omega0), not the paper's
        return model.omega0_paper, "paper" if cfg.model.kind is None else "model.omega0"
    if ph.omega0 == "computed":
        return None, "computed"
    return float(ph.omega0), "config"


def cycle_start(cfg: Config, model: Model) -> np.ndarray:
    """Where the cycle search starts (:func:`~fractaliso_cli.config.checks.cycle_start_point`);
    ConfigError naming cycle.start if it has none."""
    start = cycle_start_point(cfg, model)
    if start is not None:
        return np.array(start, dtype=np.float64)
    raise ConfigError("cycle.start", f"model '{model.name}' has no reference point on a "
                      "cycle to start the cycle search from: give cycle.start, a point on or "
                      "near the cycle (a list of one value per variable)")


def angle_variable(model: Model, observable: Observable) -> int:
    """A map's angle: the observable when it is reduced modulo a period (both paper maps),
    else the first variable with a modulus, else the last variable."""
    name = observable.text if observable.is_variable else ""
    return model.index(name if name in model.moduli else next(iter(model.moduli),
                                                               model.variables[-1]))


def _section(cfg: Config, model: Model) -> int:
    return model.index(cfg.cycle.section_variable) if cfg.cycle.section_variable else 0


def _cycle_integrator(cfg: Config) -> Integrator:
    cy = cfg.cycle
    return Integrator(cy.method, cy.rtol, cy.atol)


def period_guess(cfg: Config, model: Model, params: np.ndarray, start: np.ndarray) -> float:
    """2π/ω0 of the paper (or of a user-defined model), else :func:`rough_period`."""
    if math.isfinite(model.omega0_paper):
        return TWO_PI / model.omega0_paper
    return rough_period(model, params, start, _section(cfg, model), _cycle_integrator(cfg))


def find_cycle(cfg: Config, model: Model, params: np.ndarray,
               with_floquet: bool = False) -> CycleResult:
    """The attracting cycle (ODE) or invariant circle (map) from cfg.cycle's start;
    ``with_floquet``: the cycle's Floquet multipliers too (a map's circle: per iteration)."""
    cy = cfg.cycle
    start = cycle_start(cfg, model)
    observable = observable_of_config(cfg, model)
    if model.kind == "map":
        return map_circle(model, params, start, observable=observable,
                          angle_variable=angle_variable(model, observable),
                          n_points=cy.n_points, with_floquet=with_floquet)
    return ode_cycle(model, params, start, period_guess=period_guess(cfg, model, params, start),
                     observable=observable, integrator=_cycle_integrator(cfg),
                     transient_periods=cy.transient_periods, returns=cy.returns,
                     n_points=cy.n_points, section_variable=_section(cfg, model),
                     with_floquet=with_floquet)


def cycle_sample(cfg: Config, model: Model, params: np.ndarray) -> CycleSample:
    """States on the cycle from cfg.cycle's start, without the observable's kernels: one
    period uniform in time (ODE), an orbit of the invariant circle (map).  Raises
    CycleNotFound, or ValueError without a start."""
    start = cycle_start(cfg, model)
    if model.kind == "map":
        angle = angle_variable(model, observable_of_config(cfg, model))
        return map_cycle_sample(model, params, start, angle_variable=angle)
    return ode_cycle_sample(model, params, start,
                            period_guess=period_guess(cfg, model, params, start),
                            integrator=_cycle_integrator(cfg),
                            transient_periods=cfg.cycle.transient_periods,
                            section_variable=_section(cfg, model))


def rough_period(model: Model, params: np.ndarray, start: np.ndarray, variable: int,
                 integrator: Integrator, samples: int = 20_000) -> float:
    """A period guess for a model without omega0 (the cycle search refines it): the mean
    spacing of upward crossings of the middle of x[variable]'s range over the second half of
    [0, model.horizon] from ``start``."""
    times = np.linspace(0.0, float(model.horizon), samples)
    states, status = sample_trajectories(model, np.asarray(start, dtype=np.float64)[None, :],
                                         params, times, integrator=integrator)
    if status[0] != 0:
        raise CycleNotFound(f"the trajectory from {list(start)} failed "
                            f"({STATUS_NAMES[int(status[0])]}) while estimating the period")
    half = samples // 2
    x = states[0, half:, variable]
    level = 0.5 * (x.min() + x.max())
    up = np.flatnonzero((x[:-1] < level) & (x[1:] >= level))
    if len(up) < 3:
        raise CycleNotFound(
            f"{model.variables[variable]} crosses the middle of its range {len(up)} times over "
            f"the second half of the horizon T = {model.horizon:g}: no oscillation to estimate "
            "the period from; give model.omega0 (a rough value will do) or a longer "
            "model.horizon")
    t = times[half:]
    return float((t[up[-1]] - t[up[0]]) / (len(up) - 1))
