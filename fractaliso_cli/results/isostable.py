"""The slowest isostable coordinate ψ on a grid (`fractaliso isostable`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..analysis.isostable import Ladder, SlowMode
from .phase import PhaseResult


@dataclass
class IsostableResult:
    """ψ beside Θ on the grid of ``phase`` (its PhaseResult, with the cycle).

    ``psi`` (grid shape) ψ(x), the Richardson step over ψ_t = e^{−λt} P(φ(t, x)) at
    ``psi_time`` and k T0 later (``ladder``), NaN where the phase or the integration failed;
    ``psi_early`` ψ_t at ``psi_time``; ``psi_error`` the estimated error of ψ: the remaining
    bias (ψ_t − ψ)² / |ψ| plus the amplified integration error; ``status`` (grid shape) the
    integration status (the phase's where it failed).  ``mode`` the slow Floquet mode (λ, μ,
    v(0), w(0)); ``theta``/``cycle_points``/``left`` the N cycle points and w(θ) there (∇ψ on
    the cycle); ``eigenvalue_trajectories`` the median of log(P(t + kT0) / P(t)) / (kT0) over
    the points above the noise (``eigenvalue_points`` of them): λ from the trajectories,
    against the monodromy matrix's; ``closure`` |w(t_0) − w(0)| / |w(0)|;
    ``interpolation_error`` of the cycle's N points (relative, a bound)."""

    phase: PhaseResult
    mode: SlowMode
    ladder: Ladder
    psi: np.ndarray
    psi_early: np.ndarray
    psi_error: np.ndarray
    psi_time: np.ndarray
    status: np.ndarray
    theta: np.ndarray
    cycle_points: np.ndarray
    left: np.ndarray
    eigenvalue_trajectories: float
    eigenvalue_points: int
    closure: float
    interpolation_error: float
    warnings: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def eigenvalue(self) -> float:
        """λ = log(μ) / T0 of the monodromy matrix (a map's circle: log μ per iteration)."""
        return self.mode.exponent

    @property
    def eigenvalue_difference(self) -> float:
        """|λ_trajectories − λ| / |λ|."""
        return abs(self.eigenvalue_trajectories - self.eigenvalue) / abs(self.eigenvalue)
