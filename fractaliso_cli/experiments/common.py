"""Config → compute objects, shared by every command."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.cycle import CycleResult, map_circle, ode_cycle
from ..analysis.phase import PhaseProblem
from ..config import Config
from ..integrate.api import Integrator
from ..models import Model, get_model

TWO_PI = 2.0 * math.pi


def resolve_model(cfg: Config) -> tuple[Model, np.ndarray]:
    model = get_model(cfg.model.name)
    return model, model.parameter_vector(cfg.model.parameters)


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
    elif model.reference is not None:
        start = np.array(model.reference.point, dtype=np.float64)
    else:
        raise ValueError(f"model '{model.name}' has no reference point: set cycle.start")
    observable_name = cfg.phase.observable or model.observable
    observable = model.index(observable_name)
    if model.kind == "map":
        # The angle is the observable when it is reduced modulo a period (both paper maps).
        angle = observable_name if observable_name in model.moduli else next(
            iter(model.moduli), model.variables[-1])
        return map_circle(model, params, start, observable=observable,
                          angle_variable=model.index(angle), n_points=cy.n_points)
    section = model.index(cy.section_variable) if cy.section_variable else 0
    return ode_cycle(model, params, start, period_guess=TWO_PI / model.omega0_paper,
                     observable=observable,
                     integrator=Integrator(cy.method, cy.rtol, cy.atol),
                     transient_periods=cy.transient_periods, returns=cy.returns,
                     n_points=cy.n_points, section_variable=section)


def phase_problem(cfg: Config, model: Model, params: np.ndarray,
                  cycle: CycleResult | None = None) -> tuple[PhaseProblem, str]:
    """The phase problem of cfg and where its ω0 came from ('paper', 'computed', 'config')."""
    ph = cfg.phase
    if ph.omega0 == "paper":
        omega0, source = model.omega0_paper, "paper"
    elif ph.omega0 == "computed":
        cycle = cycle or find_cycle(cfg, model, params)
        omega0, source = cycle.omega0, "computed"
    else:
        omega0, source = float(ph.omega0), "config"
    problem = PhaseProblem(
        model=model,
        params=tuple(float(v) for v in params),
        omega0=omega0,
        observable=model.index(ph.observable or model.observable),
        horizon=float(ph.horizon if ph.horizon is not None else model.horizon),
        window=ph.window or model.window,
        integrator=phase_integrator(cfg, model),
        radius=float(ph.domain_radius or model.domain_radius),
    )
    return problem, source


def grid_points(cfg: Config, model: Model) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Coordinates of each varied axis and the (N, dim) initial conditions, C order."""
    grid = cfg.grid
    coords = {v: np.linspace(a.start, a.stop, a.num) for v, a in grid.axes.items()}
    mesh = np.meshgrid(*coords.values(), indexing="ij")
    x0 = np.empty((mesh[0].size, model.dim))
    for v, values in zip(coords, mesh):
        x0[:, model.index(v)] = values.ravel()
    for v, value in grid.fixed.items():
        x0[:, model.index(v)] = value
    return coords, x0
