"""The phase sensitivity coefficient on a set A (`fractaliso psc`, Sec. IV)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.phase import PhaseProblem
from ..analysis.sensitivity import SensitivityResult
from ..config import SegmentSpec
from ..execution.engine import RunStats
from .check import ConvergenceCheck
from .placement import PlacementResult


@dataclass
class PscResult:
    problem: PhaseProblem
    omega0_source: str
    variable: str
    samples: np.ndarray  # (n_pt,) coordinate of the sample points along the segment
    direction: np.ndarray  # (dim,) unit vector e
    phase_center: np.ndarray  # (n_pt,)
    phase_minus: np.ndarray  # (n_pt, m)
    phase_plus: np.ndarray  # (n_pt, m)
    sensitivity: SensitivityResult
    reference_beta: float | None
    stats: RunStats
    check: ConvergenceCheck | None = None
    segment: SegmentSpec | None = None  # the set A used (the placed one for "auto")
    placement: PlacementResult | None = None
