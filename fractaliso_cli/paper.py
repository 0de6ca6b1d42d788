"""Numbers printed in the paper, shown beside fractaliso's so that a reader can compare.

Source: A. Mauroy and I. Mezić, "Extreme phase sensitivity in systems with fractal isochrons"
(Physica D, 2018; arXiv:1506.06796), as transcribed from the LaTeX source kept with the
project's seed material:

* ``BETA``: Sec. V, caption of Fig. 11 (phase sensitivity coefficients β = 1 − α).
* ``NETWORK_MEAN``, ``NETWORK_MAX``: Appendix D, Tables table_network_mean and
  table_network_max (phase errors Δθ of the network of 100 neurons, one draw, for the pulse
  sizes {0.01, 0.05, 0.1, 0.15, 0.2, 0.5} × V_range and noise σ = 1e-6 V_range); the last
  entry of each row list is the table's "Mean" / "Maximum" row.
* ``LABELS``: the column headings of those tables, keyed by fractaliso model name.

The paper's phases were computed with MATLAB ode45 (rtol 1e-6), the printed ω0 and the
last-period Fourier average; its Fig. 13(b) (fractions above thresholds) has no printed values.
"""

from __future__ import annotations

PULSE_FRACTIONS = (0.01, 0.05, 0.1, 0.15, 0.2, 0.5)

LABELS = {
    "ml_parabolic": "ML (P)",
    "plant": "Plant (P)",
    "hindmarsh_rose": "HR (SW)",
    "ml_square_wave": "ML (SW)",
    "ml_elliptic": "ML (E)",
    "fitzhugh_rinzel": "FR (E)",
}

# Fig. 11 caption: "0.62 (FR (E)); 0.31 (ML (E)); 0.15 (ML (SW)); 0.01 (HR (SW)); 0.01 (ML (P));
# 0.00 (Plant (P))".
BETA = {
    "fitzhugh_rinzel": 0.62,
    "ml_elliptic": 0.31,
    "ml_square_wave": 0.15,
    "hindmarsh_rose": 0.01,
    "ml_parabolic": 0.01,
    "plant": 0.00,
}

# Table table_network_mean: rows 0.01 ... 0.5 × V_range, then "Mean".
NETWORK_MEAN = {
    "ml_parabolic": (1.06e-06, 5.98e-07, 1.42e-06, 2.98e-06, 4.50e-07, 1.95e-07, 1.12e-06),
    "plant": (8.14e-06, 2.97e-06, 1.05e-06, 2.16e-06, 3.32e-06, 2.13e-07, 2.97e-06),
    "hindmarsh_rose": (2.42e-07, 2.54e-07, 3.00e-07, 1.02e-06, 4.53e-07, 1.97e-06, 7.06e-07),
    "ml_square_wave": (3.92e-06, 6.85e-06, 7.39e-06, 4.73e-06, 2.04e-06, 1.97e-05, 7.44e-06),
    "ml_elliptic": (2.37e-03, 1.91e-05, 7.97e-07, 1.43e-06, 1.99e-06, 1.08e-06, 3.99e-04),
    "fitzhugh_rinzel": (9.14e-03, 1.40e-02, 3.83e-03, 8.36e-05, 1.20e-04, 1.41e-06, 4.53e-03),
}

# Table table_network_max: rows 0.01 ... 0.5 × V_range, then "Maximum".
NETWORK_MAX = {
    "ml_parabolic": (3.50e-05, 1.43e-05, 2.83e-05, 1.48e-04, 1.90e-05, 2.66e-06, 1.48e-04),
    "plant": (1.67e-04, 6.59e-05, 7.62e-06, 3.64e-05, 4.26e-05, 1.54e-05, 1.67e-04),
    "hindmarsh_rose": (8.51e-06, 4.56e-06, 3.44e-06, 5.41e-05, 7.23e-06, 4.85e-05, 5.41e-05),
    "ml_square_wave": (3.02e-05, 2.09e-04, 2.23e-04, 4.49e-05, 3.43e-05, 1.06e-03, 1.06e-03),
    "ml_elliptic": (2.32e-01, 8.59e-04, 1.73e-05, 7.45e-05, 1.32e-04, 2.99e-05, 2.32e-01),
    "fitzhugh_rinzel": (6.48e-01, 7.78e-01, 3.79e-01, 7.73e-03, 1.04e-02, 6.21e-05, 7.78e-01),
}


def paper_row(table: dict, model: str, fraction: float | None):
    """The paper's value for ``model`` at pulse size ``fraction`` × V_range (None: the summary
    row), or None where the paper has none (another model or pulse size)."""
    values = table.get(model)
    if values is None:
        return None
    if fraction is None:
        return values[-1]
    for f, v in zip(PULSE_FRACTIONS, values):
        if abs(f - fraction) <= 1e-12 * max(1.0, f):
            return v
    return None


# Fig. 9 caption: α by the two estimators, D = N − α = 2.65.
LORENZ_ALPHA = (0.34573, 0.34623)
LORENZ_D = 2.65
# Fig. 6 caption: "The size Δ* of the smallest pattern is of the order of 3 × 10^-5".
FIG6_DELTA_STAR = 3e-5
# Fig. 12 caption: the graph of the finite PRC of ML (E) has dimension 1 + β = 1.31.
FIG12_DIMENSION = 1.31

# Independent references computed for this project (not the paper's).
# Lorenz pair of Fig. 3 (y = 100, z = 319, T = 50, g = x, the paper's ω0): scipy DOP853 at
# rtol 1e-11, robust to tolerance and horizon (errata sheet, "Numerical facts").
FIG3_PHASES = {"x(0) = -48.7810": 1.014282, "x(0) = -48.7810 - 2e-4": 4.204059}
