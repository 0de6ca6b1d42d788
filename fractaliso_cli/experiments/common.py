"""Config → compute objects, shared by every command."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.cycle import CycleNotFound, CycleResult, map_circle, ode_cycle
from ..analysis.phase import PhaseProblem
from ..config import Config, ExecutionSpec
from ..execution.options import Execution
from ..integrate.api import STATUS_NAMES, Integrator, sample_trajectories
from ..models import Model, get_model
from ..models.observable import Observable, configured_observable

TWO_PI = 2.0 * math.pi


def resolve_model(cfg: Config) -> tuple[Model, np.ndarray]:
    """The config's model and parameter vector: a built-in one by name (parameters override
    its defaults), or the user-defined model of a [model] table with ``kind``."""
    if cfg.model.kind is not None:
        from ..models.user import user_model

        model = user_model(cfg.model)
        return model, model.parameter_vector()
    model = get_model(cfg.model.name)
    return model, model.parameter_vector(cfg.model.parameters)


def execution_of(spec: ExecutionSpec, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True) -> Execution:
    """The config's [execution] with the command line's choices over it (``workers`` None:
    the config's; ``progress`` False wins)."""
    return Execution(workers=spec.workers if workers is None else workers,
                     chunk_size=spec.chunk_size, scheduler=scheduler or spec.scheduler,
                     cluster=spec.cluster.model_dump() if spec.cluster else None,
                     progress=progress and spec.progress)


def phase_integrator(cfg: Config, model: Model) -> Integrator:
    ph = cfg.phase
    return Integrator(
        method=ph.method,
        rtol=ph.rtol if ph.rtol is not None else model.rtol,
        atol=ph.atol if ph.atol is not None else model.atol,
        max_steps=ph.max_steps,
        first_step=ph.first_step,
        max_step=ph.max_step if ph.max_step is not None else np.inf,
    )


def find_cycle(cfg: Config, model: Model, params: np.ndarray) -> CycleResult:
    """The attracting cycle (ODE) or invariant circle (map) from cfg.cycle's start."""
    cy = cfg.cycle
    if cy.start is not None:
        start = np.array(cy.start, dtype=np.float64)
    elif getattr(model, "start", None) is not None:  # a user-defined model's start
        start = np.array(model.start, dtype=np.float64)
    elif model.reference is not None:
        start = np.array(model.reference.point, dtype=np.float64)
    else:
        raise ValueError(f"model '{model.name}' has no reference point: set cycle.start")
    observable = observable_of_config(cfg, model)
    if model.kind == "map":
        # The angle is the observable when it is reduced modulo a period (both paper maps).
        name = observable.text if observable.is_variable else ""
        angle = name if name in model.moduli else next(iter(model.moduli), model.variables[-1])
        return map_circle(model, params, start, observable=observable,
                          angle_variable=model.index(angle), n_points=cy.n_points)
    section = model.index(cy.section_variable) if cy.section_variable else 0
    if math.isfinite(model.omega0_paper):
        period_guess = TWO_PI / model.omega0_paper
    else:  # a user-defined model without omega0
        period_guess = rough_period(model, params, start, section,
                                    Integrator(cy.method, cy.rtol, cy.atol))
    return ode_cycle(model, params, start, period_guess=period_guess,
                     observable=observable,
                     integrator=Integrator(cy.method, cy.rtol, cy.atol),
                     transient_periods=cy.transient_periods, returns=cy.returns,
                     n_points=cy.n_points, section_variable=section)


def observable_of_config(cfg: Config, model: Model) -> Observable:
    """g of cfg: phase.observable, else the model's (a variable or an expression)."""
    return configured_observable(model, cfg.phase.observable)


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


def phase_problem(cfg: Config, model: Model, params: np.ndarray,
                  cycle: CycleResult | None = None) -> tuple[PhaseProblem, str]:
    """The phase problem of cfg and where its ω0 came from ('paper', 'model.omega0' for a
    user-defined model's, 'computed', 'config')."""
    ph = cfg.phase
    if ph.omega0 == "paper":
        if not math.isfinite(model.omega0_paper):
            raise ValueError(f"model '{model.name}' has no omega0: use phase.omega0 = "
                             "\"computed\" or a number")
        # a user-defined model's omega0 is the config's (model.omega0), not the paper's
        omega0 = model.omega0_paper
        source = "paper" if cfg.model.kind is None else "model.omega0"
    elif ph.omega0 == "computed":
        cycle = cycle or find_cycle(cfg, model, params)
        omega0, source = cycle.omega0, "computed"
    else:
        omega0, source = float(ph.omega0), "config"
    problem = PhaseProblem(
        model=model,
        params=tuple(float(v) for v in params),
        omega0=omega0,
        observable=observable_of_config(cfg, model),
        horizon=float(ph.horizon if ph.horizon is not None else model.horizon),
        window=ph.window or model.window,
        integrator=phase_integrator(cfg, model),
        radius=float(ph.domain_radius or model.domain_radius),
        adaptive=ph.adaptive,
        settle_tol=ph.settle_tol,
        settle_periods=ph.settle_periods,
        min_horizon=ph.min_horizon,
        lanes=cfg.execution.lanes,
    )
    return problem, source


def grid_points(cfg: Config, model: Model, grid=None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Coordinates of each varied axis of ``grid`` (default: cfg.grid) and the (N, dim)
    initial conditions, C order; explicit points have the one coordinate ``point`` (0..N-1)."""
    grid = grid or cfg.grid
    if not grid.axes:  # explicit initial states: one "point" axis
        from ..config.points import read_points

        x0 = read_points(grid, model.dim)
        return {"point": np.arange(len(x0))}, x0
    coords = {v: np.linspace(a.start, a.stop, a.num) for v, a in grid.axes.items()}
    mesh = np.meshgrid(*coords.values(), indexing="ij")
    x0 = np.empty((mesh[0].size, model.dim))
    for v, values in zip(coords, mesh):
        x0[:, model.index(v)] = values.ravel()
    for v, value in grid.fixed.items():
        x0[:, model.index(v)] = value
    return coords, x0
