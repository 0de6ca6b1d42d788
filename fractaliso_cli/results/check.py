"""The convergence check of a run: a seeded sample re-run at tighter settings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ConvergenceCheck:
    indices: np.ndarray  # (k,) rows of the batch that were re-run
    reference: np.ndarray  # (k,) phases at the check's settings
    change: np.ndarray  # (k,) geodesic |ΔΘ − shift|, NaN where either phase is NaN
    shift: float  # common shift removed (rad), from an inexact ω0
    rtol: float
    horizon: float
    threshold: float
    fraction_failed: float
    max_change: float
    median_change: float
    max_fraction: float

    @property
    def passed(self) -> bool:
        return self.fraction_failed <= self.max_fraction

    def summary(self) -> str:
        verdict = "passed" if self.passed else "FAILED"
        return (f"convergence check {verdict}: {100 * self.fraction_failed:.1f}% of "
                f"{len(self.indices)} re-run points moved by more than {self.threshold:g} rad "
                f"at rtol {self.rtol:g}, T = {self.horizon:g} (largest change "
                f"{self.max_change:.2e}, median {self.median_change:.2e}, after removing a "
                f"common shift of {self.shift:+.2e} rad; limit {100 * self.max_fraction:g}%)")
