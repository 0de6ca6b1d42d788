"""Finite-time Lyapunov exponents on a grid and sampled trajectories (Sec. III, Figs. 3, 4, 7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.phase import PhaseProblem
from ..execution.engine import RunStats
from ..integrate.api import Integrator
from ..models import Model


@dataclass
class FtleResult:
    model: Model
    horizon: float
    threshold: float | None
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    ftle: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    integrator: Integrator
    stats: RunStats
    cycle: object | None = None  # a map's invariant circle (a CycleResult), drawn over the field
    lanes: int | str = "auto"  # the kernels' lane setting ([execution] lanes)


@dataclass
class TrajectoriesResult:
    problem: PhaseProblem
    omega0_source: str
    labels: list[str]
    initial: np.ndarray  # (k, n)
    time: np.ndarray  # (nt,)
    states: np.ndarray  # (k, nt, n)
    phase: np.ndarray  # (k,) asymptotic phases (the phase settings of cfg)
    variable: str
