"""Θ on a grid (`fractaliso phase`, Figs. 1, 2, 5, 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem
from ..execution.engine import RunStats
from .check import ConvergenceCheck


@dataclass
class PhaseResult:
    """Θ on a grid: ``phase`` has shape (num of axis 1[, num of axis 2]), NaN off the basin.
    With ``phase.gradient``: ``gradient`` (grid shape + (n,)) ∂Θ/∂x_k, NaN where it failed,
    ``gradient_status`` (grid shape) the status of its integration."""

    problem: PhaseProblem
    omega0_source: str
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    phase: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    horizon: np.ndarray  # horizon used per point (the adaptive horizon map)
    converged: np.ndarray  # 1 settled, 0 not by T_max, -1 fixed horizon
    cycle: CycleResult | None
    stats: RunStats
    check: ConvergenceCheck | None = None
    initial: np.ndarray | None = None  # (n, dim) the explicit initial states (grid.points)
    gradient: np.ndarray | None = None
    gradient_status: np.ndarray | None = None
    gradient_seconds: float = float("nan")

    @property
    def summary(self) -> str:
        return self.stats.summary

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(self.status))

    @property
    def gradient_norm(self) -> np.ndarray | None:
        """|∇Θ| (grid shape), NaN where the gradient failed; None without a gradient."""
        if self.gradient is None:
            return None
        return np.sqrt(np.sum(self.gradient * self.gradient, axis=-1))
