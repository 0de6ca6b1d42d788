"""Config → compute objects, shared by every command."""

from __future__ import annotations

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem
from ..config import Config, ExecutionSpec
from ..execution.options import Execution
from ..integrate.api import Integrator
from ..models import Model, get_model
from .cycles import configured_omega0, find_cycle, observable_of_config
from .observable_check import check_observable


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
    the config's; ``progress`` False wins).  A scheduler given only by the config is checked
    here (the command line's is checked before the config is loaded): ConfigError if it does
    not answer."""
    if spec.scheduler and not scheduler:
        from ..config import ConfigError
        from ..config.options import OptionError, check_scheduler

        try:
            check_scheduler(spec.scheduler, option="execution.scheduler")
        except OptionError as exc:
            raise ConfigError("execution.scheduler", exc.message) from None
    return Execution(workers=spec.workers if workers is None else workers,
                     chunk_size=spec.chunk_size, chunk_seconds=spec.chunk_seconds,
                     scheduler=scheduler or spec.scheduler,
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


def phase_problem(cfg: Config, model: Model, params: np.ndarray,
                  cycle: CycleResult | None = None) -> tuple[PhaseProblem, str]:
    """The phase problem of cfg and where its ω0 came from ('paper', 'model.omega0' for a
    user-defined model's, 'computed', 'config')."""
    ph = cfg.phase
    omega0, source = configured_omega0(cfg, model)
    check_observable(cfg, model, params)
    if omega0 is None:
        cycle = cycle or find_cycle(cfg, model, params)
        omega0 = cycle.omega0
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
