"""Self-similar patterns of a phase profile along a line (paper Sec. III, Fig. 6).

Along x = 2 the map's phase is a nest of patterns, each a staircase over which Θ winds once
around the circle; consecutive patterns are separated where Θ, taken in [0, 2π), wraps through
0.  The patterns shrink towards a centre but stop at a smallest size Δ*: an almost phaseless
set, not a fractal one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def wrap_points(coord: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Coordinates where Θ mod 2π wraps through 0 between neighbouring samples (a raw jump of
    more than π), at the midpoint of the two samples; NaN samples are skipped."""
    coord, phase = np.asarray(coord, float), np.mod(np.asarray(phase, float), 2 * np.pi)
    ok = np.isfinite(phase)
    coord, phase = coord[ok], phase[ok]
    jump = np.flatnonzero(np.abs(np.diff(phase)) > np.pi)
    return 0.5 * (coord[jump] + coord[jump + 1])


def pattern_widths(coord: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Widths of the complete patterns on the line (between consecutive wraps); those cut by
    the ends of the line are left out."""
    return np.diff(wrap_points(coord, phase))


class SmallestPattern(NamedTuple):
    delta: float  # Δ*, the smallest complete pattern (NaN when fewer than two wraps)
    resolution: float  # the sample spacing, which bounds how small a pattern can be seen
    widths: np.ndarray  # every complete pattern, as pattern_widths gives them


def smallest_pattern(coord: np.ndarray, phase: np.ndarray) -> SmallestPattern:
    """Δ* of the line, with the sample spacing and the widths it was taken from."""
    widths = pattern_widths(coord, phase)
    resolution = float(np.min(np.diff(np.asarray(coord, float)))) if len(coord) > 1 else np.nan
    return SmallestPattern(float(widths.min()) if len(widths) else np.nan, resolution, widths)
