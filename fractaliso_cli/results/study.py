"""β at several settings with a verdict (`fractaliso study`, Sec. IV and V)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..analysis.phase import PhaseProblem
from ..analysis.sensitivity import SensitivityResult
from ..analysis.study import Verdict
from ..config import SegmentSpec
from .placement import PlacementResult


@dataclass
class StudyLevel:
    label: str  # "T = 4000", "n_pt = 2500", "A2: x in [...] at y = ..."
    setting: float  # T, n_pt, or the segment's index
    sensitivity: SensitivityResult
    wall_s: float  # spent computing this level (when it was computed, if reused)
    nfev: int  # RHS evaluations this level added
    how: str  # "from t = 0", "continued from T = 4000", "reused", "new points only", ...
    segment: SegmentSpec | None = None


@dataclass
class StudyResult:
    kind: str
    problem: PhaseProblem
    omega0_source: str
    levels: list[StudyLevel]
    verdict: Verdict
    spread: dict
    reference_beta: float | None
    wall_s: float
    placement: PlacementResult | None = None
    notes: list[str] = field(default_factory=list)  # settings the study overrode, and why
    horizon: dict = field(default_factory=dict)  # horizon studies: β∞ and still-moving phases

    @property
    def settings(self) -> np.ndarray:
        return np.array([lv.setting for lv in self.levels], dtype=float)

    @property
    def betas(self) -> np.ndarray:
        return np.array([lv.sensitivity.beta for lv in self.levels])

    @property
    def errors(self) -> np.ndarray:
        return np.array([lv.sensitivity.fit.stderr for lv in self.levels])
