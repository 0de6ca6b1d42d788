"""Δ* of Fig. 6: the self-similar patterns of a phase profile, found where Θ wraps through 0."""

import numpy as np
import pytest

from fractaliso_cli.analysis.patterns import pattern_widths, smallest_pattern, wrap_points


def _staircase(separators, y):
    """Θ winding once over each interval between separators, in 4 plateaus (as along x = 2)."""
    theta = np.zeros_like(y)
    for left, right in zip(separators[:-1], separators[1:]):
        inside = (y >= left) & (y < right)
        u = (y[inside] - left) / (right - left)
        theta[inside] = 2 * np.pi * (np.floor(4 * u) + 0.5) / 4
    return theta


def test_widths_are_the_distances_between_wraps():
    separators = np.array([0.1, 0.3, 0.35, 0.37, 0.38, 0.6])
    y = np.linspace(0.0, 1.0, 100_001)
    theta = _staircase(separators, y)
    theta[(y < 0.1) | (y >= 0.6)] = 0.2  # outside: flat near 0
    # Entering the first pattern from 0.2 does not wrap (0.2 -> π/4); leaving the last one
    # does (7π/4 -> 0.2), so the wraps are every separator but the first.
    np.testing.assert_allclose(wrap_points(y, theta), separators[1:], atol=1e-5)
    np.testing.assert_allclose(pattern_widths(y, theta), [0.05, 0.02, 0.01, 0.22], atol=2e-5)
    delta, resolution, widths = smallest_pattern(y, theta)
    assert delta == pytest.approx(0.01, abs=2e-5) and resolution == pytest.approx(1e-5)
    np.testing.assert_array_equal(widths, pattern_widths(y, theta))


def test_nan_samples_and_a_line_without_patterns():
    y = np.linspace(0.0, 1.0, 1001)
    theta = np.mod(2 * np.pi * 2.5 * y, 2 * np.pi)  # wraps at y = 0.4 and 0.8
    theta[::7] = np.nan
    np.testing.assert_allclose(pattern_widths(y, theta), [0.4], atol=2e-3)
    assert np.isnan(smallest_pattern(y, np.full_like(y, 1.0))[0])
