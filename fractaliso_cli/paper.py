"""The one declaration of the paper's numbers, and of the independent references beside them.

Source: A. Mauroy and I. Mezić, "Extreme phase sensitivity in systems with fractal isochrons"
(Physica D, 2018; arXiv:1506.06796), as transcribed from the LaTeX source kept with the
project's seed material.  Every number the paper prints that fractaliso shows or judges is an
entry of :data:`PAPER` (key → :class:`Value` with its table, figure or caption), or a row of
the Appendix D tables below.  Configs ask for one with ``reference = "paper"`` (the paper's β
of the config's model), report rows and figures by key; nothing else in the project types a
paper number (``tests/test_paper.py`` greps for them).

The independent references (not the paper's) are :data:`REFERENCE`, each with its provenance.

The paper's phases were computed with MATLAB ode45 (rtol 1e-6), the printed ω0 and the
last-period Fourier average; its Fig. 13(b) (fractions above thresholds) has no printed values.

Every mapping here is read when it is used (``BETA`` and ``OMEGA0`` are views of ``PAPER``), so
changing one entry changes every row and figure that shows it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Value:
    """One printed (or independently computed) number and where it comes from."""

    value: float
    source: str


_SIMU = "Appendix C, Table table_simu (omega_0 for ode45)"
_FIG11 = ("Fig. 11 caption: \"0.62 (FR (E)); 0.31 (ML (E)); 0.15 (ML (SW)); 0.01 (HR (SW)); "
          "0.01 (ML (P)); 0.00 (Plant (P))\"")
_FIG10 = "Fig. 10 caption: \"It is always equal to zero\" (x = 2, 10, 100, 1000; the Fig. 1(b) map)"

PAPER: dict[str, Value] = {
    # ω0 of every model (Table table_simu; maps: 2π ν0 with ν0 as printed in Sec. III.B)
    "omega0:vdp": Value(0.942958, _SIMU),
    "omega0:lorenz": Value(15.4547, _SIMU),
    "omega0:mezic_map": Value(1.53828241, _SIMU + "; Sec. III.B prints nu_0 = 0.24482525"),
    "omega0:fig1b_map": Value(3.52690624, _SIMU),
    "omega0:ml_square_wave": Value(0.008870246, _SIMU),
    "omega0:ml_elliptic": Value(0.0037015, _SIMU),
    "omega0:ml_parabolic": Value(0.075131, _SIMU),
    "omega0:hindmarsh_rose": Value(0.014586, _SIMU),
    "omega0:fitzhugh_rinzel": Value(0.008218, _SIMU),
    "omega0:plant": Value(0.00058225, _SIMU),
    # β of every model of Figs. 8-11
    "beta:vdp": Value(0.0, "Fig. 8 caption: \"We obtain beta = 0 for the Van der Pol model\""),
    "beta:lorenz": Value(0.65, "Fig. 8 caption: \"beta = 0.65 for the Lorenz model\""),
    "beta:mezic_map": Value(0.0, _FIG10),
    "beta:fig1b_map": Value(0.0, _FIG10),
    "beta:fitzhugh_rinzel": Value(0.62, _FIG11),
    "beta:ml_elliptic": Value(0.31, _FIG11),
    "beta:ml_square_wave": Value(0.15, _FIG11),
    "beta:hindmarsh_rose": Value(0.01, _FIG11),
    "beta:ml_parabolic": Value(0.01, _FIG11),
    "beta:plant": Value(0.00, _FIG11),
    # Lorenz: α by both estimators and D (Fig. 9 caption)
    "alpha1:lorenz": Value(0.34573, "Fig. 9 caption: \"alpha = 0.34573 with the first method\""),
    "alpha2:lorenz": Value(0.34623, "Fig. 9 caption: \"alpha = 0.34623 with the second "
                                    "method\" (delta_theta = 0.5)"),
    "D:lorenz": Value(2.65, "Fig. 9 caption: \"the fractal dimension is equal to 2.65\""),
    # Fig. 6 and Fig. 12
    "delta_star:fig6": Value(3e-5, "Fig. 6 caption: \"The size Delta* of the smallest pattern "
                                   "is of the order of 3 x 10^-5\""),
    "dimension:fig12": Value(1.31, "Fig. 12 / Sec. V: the graph of the finite PRC of ML (E) has "
                                   "dimension 1 + beta = 1 + 0.31"),
}

# Independent references computed for this project (not the paper's), with provenance.
_ERRATA = "DOP853 rtol 1e-11, Poincaré section (project errata sheet, reference cycle values)"
REFERENCE: dict[str, Value] = {
    "omega0:vdp": Value(0.9429558474, _ERRATA),
    "omega0:lorenz": Value(15.45463607, _ERRATA),
    "omega0:ml_square_wave": Value(0.008906246616, _ERRATA),
    "omega0:ml_elliptic": Value(0.003701192794, _ERRATA),
    "omega0:ml_parabolic": Value(0.07513273223, _ERRATA),
    "omega0:hindmarsh_rose": Value(0.01458574983, _ERRATA),
    "omega0:fitzhugh_rinzel": Value(0.008218037381, _ERRATA),
    "omega0:plant": Value(0.0005822172974, _ERRATA + "; the corrected Plant model"),
    "nu0:mezic_map": Value(0.244825195898, "weighted Birkhoff average, the same at N = 1e5, "
                                           "1e6, 1e7 to 1e-13 (project errata sheet, item 13)"),
    "nu0:fig1b_map": Value(0.5613245623, "exact: the attractor is x = nu0, on which y rotates "
                                         "by nu0 (errata item 14)"),
    # Lorenz pair of Fig. 3 (y = 100, z = 319, T = 50, g = x, the paper's ω0)
    "fig3:x(0) = -48.7810": Value(1.014282, "scipy DOP853 at rtol 1e-11, robust to tolerance "
                                            "and horizon (errata sheet, numerical facts)"),
    "fig3:x(0) = -48.7810 - 2e-4": Value(4.204059, "scipy DOP853 at rtol 1e-11, robust to "
                                                   "tolerance and horizon (errata sheet)"),
}


def paper(key: str) -> float:
    """The paper's value ``key`` (KeyError naming the known keys if there is none)."""
    try:
        return PAPER[key].value
    except KeyError:
        raise KeyError(f"the paper declares no {key!r} (known: {', '.join(PAPER)})") from None


def source(key: str) -> str:
    return PAPER[key].source


class _View(Mapping):
    """``PAPER`` (or ``REFERENCE``) entries ``<prefix>:<name>`` as a mapping name → value, read
    at every access."""

    def __init__(self, table: dict, prefix: str):
        self._table, self._prefix = table, prefix + ":"

    def __getitem__(self, name):
        return self._table[self._prefix + name].value

    def __iter__(self):
        return (k[len(self._prefix):] for k in self._table if k.startswith(self._prefix))

    def __len__(self):
        return sum(1 for _ in self)


BETA = _View(PAPER, "beta")
OMEGA0 = _View(PAPER, "omega0")
FIG3_PHASES = _View(REFERENCE, "fig3")

PULSE_FRACTIONS = (0.01, 0.05, 0.1, 0.15, 0.2, 0.5)

LABELS = {
    "ml_parabolic": "ML (P)",
    "plant": "Plant (P)",
    "hindmarsh_rose": "HR (SW)",
    "ml_square_wave": "ML (SW)",
    "ml_elliptic": "ML (E)",
    "fitzhugh_rinzel": "FR (E)",
}

# Appendix D, Table table_network_mean (phase errors Δθ of the network of 100 neurons, one draw,
# for the pulse sizes PULSE_FRACTIONS × V_range and noise σ = 1e-6 V_range): rows 0.01 ... 0.5 ×
# V_range, then the table's "Mean" row.
NETWORK_MEAN = {
    "ml_parabolic": (1.06e-06, 5.98e-07, 1.42e-06, 2.98e-06, 4.50e-07, 1.95e-07, 1.12e-06),
    "plant": (8.14e-06, 2.97e-06, 1.05e-06, 2.16e-06, 3.32e-06, 2.13e-07, 2.97e-06),
    "hindmarsh_rose": (2.42e-07, 2.54e-07, 3.00e-07, 1.02e-06, 4.53e-07, 1.97e-06, 7.06e-07),
    "ml_square_wave": (3.92e-06, 6.85e-06, 7.39e-06, 4.73e-06, 2.04e-06, 1.97e-05, 7.44e-06),
    "ml_elliptic": (2.37e-03, 1.91e-05, 7.97e-07, 1.43e-06, 1.99e-06, 1.08e-06, 3.99e-04),
    "fitzhugh_rinzel": (9.14e-03, 1.40e-02, 3.83e-03, 8.36e-05, 1.20e-04, 1.41e-06, 4.53e-03),
}

# Appendix D, Table table_network_max: rows 0.01 ... 0.5 × V_range, then "Maximum".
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
