"""Reliability of a network of impulse-driven neurons (Fig. 13, Appendix D)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem
from ..execution.engine import RunStats
from .check import ConvergenceCheck


@dataclass
class MemberResult:
    label: str
    model: str
    title: str
    beta: float | None
    beta_source: str
    direction: str
    v_range: float
    cycle: CycleResult
    omega0_source: str
    problem: PhaseProblem
    theta: np.ndarray  # (R, P, N)
    xi: np.ndarray  # (R, P, N)
    phase: np.ndarray  # (R, P, N) Θ(x + e)
    phase_perturbed: np.ndarray  # (R, P, N) Θ(x + e (1 + ξ/‖e‖))
    status: np.ndarray  # (R, P, N, 2)
    nfev: np.ndarray  # (R, P, N, 2)
    error: np.ndarray  # (R, P, N) Δθ, NaN where either phase failed
    converged: np.ndarray | None = None  # (R, P, N, 2) 1 settled, 0 not, -1 fixed horizon
    horizon_used: np.ndarray | None = None  # (R, P, N, 2)
    check: ConvergenceCheck | None = None  # on the x + e states (cfg.check)

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(np.isnan(self.error)))


@dataclass
class NetworkResult:
    name: str
    description: str
    seed: int
    neurons: int
    noise: float
    pulse_fractions: np.ndarray
    thresholds: np.ndarray
    repetitions: int
    phases_mode: str
    sort: str
    members: list[MemberResult]
    stats: RunStats

    # Statistics: arrays over (member, repetition, pulse) or (member, repetition).
    def mean_error(self) -> np.ndarray:
        return np.stack([_nanmean(m.error, axis=-1) for m in self.members])

    def max_error(self) -> np.ndarray:
        return np.stack([_nanmax(m.error, axis=-1) for m in self.members])

    def overall_mean(self) -> np.ndarray:
        return np.stack([_nanmean(m.error.reshape(self.repetitions, -1), axis=-1)
                         for m in self.members])

    def overall_max(self) -> np.ndarray:
        return np.stack([_nanmax(m.error.reshape(self.repetitions, -1), axis=-1)
                         for m in self.members])

    def frac_above(self) -> np.ndarray:
        """(member, repetition, pulse, threshold)"""
        return np.stack([_frac(m.error, self.thresholds) for m in self.members])

    def overall_frac_above(self) -> np.ndarray:
        """(member, repetition, threshold), over every pulse size (Fig. 13(b))"""
        return np.stack([_frac(m.error.reshape(self.repetitions, -1), self.thresholds)
                         for m in self.members])


def _nanmean(a, axis):
    ok = np.isfinite(a)
    cnt = ok.sum(axis=axis)
    s = np.where(ok, a, 0.0).sum(axis=axis)
    return np.where(cnt > 0, s / np.maximum(cnt, 1), np.nan)


def _nanmax(a, axis):
    ok = np.isfinite(a)
    m = np.where(ok, a, -np.inf).max(axis=axis)
    return np.where(ok.any(axis=axis), m, np.nan)


def _frac(err, thresholds):
    ok = np.isfinite(err)
    cnt = np.maximum(ok.sum(axis=-1), 1)[..., None]
    above = (np.where(ok, err, -np.inf)[..., None] > thresholds).sum(axis=-2)
    return np.where(ok.any(axis=-1)[..., None], above / cnt, np.nan)
