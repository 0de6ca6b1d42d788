"""Where to put the set A: segments through the densest part of the high-phase-variation set.

The estimate of β is tight only where the segment A crosses the phaseless set often (Sec. IV:
⟨f⟩ at small ε is carried by the sample points whose ε-neighbourhood holds an isochron jump).
From a coarse 2-D phase field Θ[i, j], the set is marked where Θ differs from a grid
neighbour by more than δθ on the circle (or borders a NaN cell: the basin boundary).  Every
segment along a grid row or column, of a given length, is scored by the fraction of its cells
within ``radius`` cells of a jump along the segment, and the best non-overlapping ones are
proposed.

Sampling *along* the chosen segment stays uniform: ⟨f⟩ is a Lebesgue average over A, which
refinement near the jumps would bias.  Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation

from .phase import geodesic_distance


@dataclass(frozen=True)
class SegmentProposal:
    """A segment along ``variable`` from ``start`` to ``stop`` with ``fixed`` = {other axis:
    value}; ``density`` is the fraction of its cells near the high-variation set."""

    variable: str
    start: float
    stop: float
    fixed: dict
    density: float

    def describe(self) -> str:
        where = ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items())
        return (f"{self.variable} in [{self.start:g}, {self.stop:g}] at {where}: "
                f"{100 * self.density:.0f}% of the segment near the high-variation set")


def high_variation_set(theta: np.ndarray, delta_theta: float = 0.5,
                       axes: tuple[int, ...] = (0, 1)) -> np.ndarray:
    """Boolean mask of the cells of a 2-D phase field whose phase differs from a neighbour's
    along ``axes`` by more than ``delta_theta`` (geodesic), or which border a cell outside the
    basin."""
    finite = np.isfinite(theta)
    mask = np.zeros(theta.shape, dtype=bool)
    for axis in axes:
        a = np.take(theta, np.arange(theta.shape[axis] - 1), axis=axis)
        b = np.take(theta, np.arange(1, theta.shape[axis]), axis=axis)
        fa = np.take(finite, np.arange(theta.shape[axis] - 1), axis=axis)
        fb = np.take(finite, np.arange(1, theta.shape[axis]), axis=axis)
        with np.errstate(invalid="ignore"):
            jump = (fa & fb & (geodesic_distance(a, b) > delta_theta)) | (fa != fb)
        lo = [slice(None), slice(None)]
        hi = [slice(None), slice(None)]
        lo[axis] = slice(0, -1)
        hi[axis] = slice(1, None)
        mask[tuple(lo)] |= jump & fa
        mask[tuple(hi)] |= jump & fb
    return mask


def _window_sums(near: np.ndarray, length: int) -> np.ndarray:
    """Sums of ``length`` consecutive cells along axis 1: (rows, cols − length + 1)."""
    c = np.concatenate([np.zeros((near.shape[0], 1)), np.cumsum(near, axis=1)], axis=1)
    return c[:, length:] - c[:, :-length]


def propose_segments(coords: dict[str, np.ndarray], theta: np.ndarray, *, length: float = 0.5,
                     delta_theta: float = 0.5, radius: int = 1, variable: str | None = None,
                     count: int = 5) -> tuple[list[SegmentProposal], np.ndarray]:
    """Ranked segments through the high-variation set of ``theta`` (shape of the two axes of
    ``coords``, in order) and the mask itself.  ``length`` is a fraction of the axis range;
    successive proposals along the same axis are at least a tenth of the other axis apart."""
    names = list(coords)
    mask = high_variation_set(theta, delta_theta)
    candidates = []
    for axis, name in enumerate(names):
        if variable is not None and name != variable:
            continue
        other = names[1 - axis]
        along = coords[name]
        # Jumps *along* the segment count: a segment lying on a single isochron jump line
        # crosses nothing.
        crossing = high_variation_set(theta, delta_theta, axes=(axis,))
        near = binary_dilation(crossing, iterations=radius) if radius > 0 else crossing
        # rows: positions on the other axis
        grid, raw = (near, crossing) if axis == 1 else (near.T, crossing.T)
        n_cells = max(2, min(len(along), int(round(length * len(along)))))
        dens = _window_sums(grid.astype(float), n_cells) / n_cells
        # Ties (whole windows inside a dense band) go to more marked cells, then to windows
        # away from the edges of the field.
        tie = _window_sums(raw.astype(float), n_cells) / n_cells
        centre = np.abs(np.arange(dens.shape[1]) + n_cells / 2 - grid.shape[1] / 2)
        for row in range(dens.shape[0]):
            key = dens[row] + 1e-3 * tie[row] - 1e-6 * centre / grid.shape[1]
            start = int(np.argmax(key))
            edge = abs(row - (grid.shape[0] - 1) / 2) / grid.shape[0]
            candidates.append((float(dens[row, start]), float(tie[row, start]), -edge, name,
                               other, row, start, n_cells))
    candidates.sort(key=lambda c: (-c[0], -c[1], -c[2]))
    chosen: list[SegmentProposal] = []
    taken: dict[str, list[int]] = {}
    for dens, _, _, name, other, row, start, n_cells in candidates:
        gap = max(1, len(coords[other]) // 10)
        if any(abs(row - r) < gap for r in taken.get(name, [])):
            continue
        along = coords[name]
        chosen.append(SegmentProposal(name, float(along[start]),
                                      float(along[start + n_cells - 1]),
                                      {other: float(coords[other][row])}, dens))
        taken.setdefault(name, []).append(row)
        if len(chosen) == count:
            break
    return chosen, mask
