"""Proposed sets A through the phaseless set of a coarse phase field (Sec. IV)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.phase import PhaseProblem
from ..analysis.placement import SegmentProposal
from ..execution.engine import RunStats


@dataclass
class PlacementResult:
    problem: PhaseProblem
    coords: dict[str, np.ndarray]
    theta: np.ndarray  # (n0, n1) the coarse phase field
    mask: np.ndarray  # (n0, n1) its high-variation set
    proposals: list[SegmentProposal]
    stats: RunStats
