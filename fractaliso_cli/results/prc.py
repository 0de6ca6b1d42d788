"""Finite phase response curves and their box-counting dimension (Fig. 12)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem
from ..analysis.prc import BoxCount
from ..execution.engine import RunStats
from .check import ConvergenceCheck


@dataclass
class PrcCurve:
    """Z on one set of phases: ``theta`` (n,), ``phase`` and ``z`` (n_amplitudes, n),
    ``status`` (n_amplitudes, n), ``reference`` the subtracted phase (θ or Θ(x^γ(θ)))."""

    theta: np.ndarray
    states: np.ndarray
    phase: np.ndarray
    z: np.ndarray
    status: np.ndarray
    reference: np.ndarray
    window: tuple[float, float]
    box: list[BoxCount | None]


@dataclass
class PrcResult:
    problem: PhaseProblem
    omega0_source: str
    cycle: CycleResult
    direction: np.ndarray  # (dim,) unit vector
    direction_label: str
    amplitudes: np.ndarray
    reference_kind: str
    full: PrcCurve
    closeup: PrcCurve | None
    check_theta: np.ndarray
    check_phase: np.ndarray
    check_error: float  # max |Θ(x^γ(θ)) − θ| over the check points (geodesic)
    beta: float | None
    beta_source: str
    warnings: list[str]
    stats: RunStats
    converged: np.ndarray | None = None  # (batch,) 1 settled, 0 not, -1 fixed horizon
    horizon_used: np.ndarray | None = None
    check: ConvergenceCheck | None = None
