"""Whether an observable g can give a phase: its first Fourier coefficient on the cycle.

The Fourier average of eq. (Fourier_av) tends to c1 e^{iΘ(x)} with
c1 = (1/T0) ∫_0^{T0} g(γ(t)) e^{-i ω0 t} dt, the first Fourier coefficient of g along the
cycle γ (Sec. II.C: g needs c1 ≠ 0).  Where c1 vanishes (g constant on the cycle, or a cycle
symmetric under a map that g's first harmonic changes sign under, such as Van der Pol's
(x, y) → (−x, −y) and g = x²), the average decays to integration error and its argument is
noise.  The measure is scale-free: ρ = |c1| / sqrt(⟨|g − ⟨g⟩|²⟩), 1/√2 for g = cos ω0 t.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_FIRST_HARMONIC = 1e-3
"""ρ below which the phases are refused: c1 then is no larger than the integration error."""

CONSTANT_SPREAD = 1e-12
"""g whose spread is below this times its size is constant on the cycle (round-off)."""


@dataclass(frozen=True)
class HarmonicCheck:
    """ρ = |c1| / rms(g − ⟨g⟩) on the cycle; ``constant``: g does not vary on it (ρ = 0);
    ``nonfinite``: the index of a sample where g is NaN or infinite, else -1."""

    ratio: float
    constant: bool
    nonfinite: int

    @property
    def passed(self) -> bool:
        return self.nonfinite < 0 and self.ratio >= MIN_FIRST_HARMONIC


def first_harmonic(g: np.ndarray, phases: np.ndarray,
                   weights: np.ndarray | None = None) -> HarmonicCheck:
    """ρ of g sampled at ``phases`` = ω0 t on the cycle.

    ``g`` (k,) complex, ``phases`` (k,), ``weights`` (k,) summing to 1 (None: the uniform
    trapezoid rule of samples evenly spaced over one period); c1 = Σ w g e^{-iθ}."""
    g = np.asarray(g, dtype=np.complex128)
    bad = np.flatnonzero(~np.isfinite(g))
    if len(bad):
        return HarmonicCheck(float("nan"), False, int(bad[0]))
    w = np.full(len(g), 1.0 / len(g)) if weights is None else np.asarray(weights)
    mean = np.sum(w * g)
    spread = float(np.sqrt(np.sum(w * np.abs(g - mean) ** 2)))
    if spread <= CONSTANT_SPREAD * float(np.max(np.abs(g))):
        return HarmonicCheck(0.0, True, -1)
    c1 = np.sum(w * g * np.exp(-1j * np.asarray(phases)))
    return HarmonicCheck(float(abs(c1)) / spread, False, -1)
