"""The paper's quantities and figures, each tied to a shipped config and a command.

Reference values are copied here with their provenance: the paper's (Mauroy & Mezić, tables and
captions) and independent ones computed for this project (DOP853 at rtol 1e-11 with Poincaré
sections; the team's errata sheet).  Nothing here is read from outside the project.
"""

from __future__ import annotations

from dataclasses import dataclass

SECTIONS = {
    "II": "II. Phase functions and isochrons (Figs. 1, 2, 5, 6)",
    "III": "III. Phase sensitivity and finite-time Lyapunov exponents (Figs. 3, 4, 7)",
    "IV": "IV. Phase sensitivity coefficient and fractal dimension (Figs. 8, 9, 10)",
    "V": "V. Bursting neurons (Figs. 11, 12)",
    "D": "Appendix D. Network reliability (Fig. 13, Tables III-IV)",
}


@dataclass(frozen=True)
class Job:
    """One run of a command on a shipped config (its result file: the command's suffix)."""

    id: str
    section: str
    command: str
    config: str
    profile: str | None = None
    caption: str = ""
    # psc rows: the paper's β and how far ours may be from it (beyond 2 standard errors)
    beta_paper: float | None = None
    beta_tol: float = 0.05
    explained: str = ""  # why a difference from the paper is expected, if it is
    # study rows: the setting (T, n_pt, or set A's index) at which the paper's β applies
    paper_setting: float | None = None


_BURSTING = [
    ("ml_parabolic", "ML (P)", 0.01, ""),
    ("plant", "Plant (P)", 0.00, ""),
    ("hindmarsh_rose", "HR (SW)", 0.01, ""),
    ("ml_square_wave", "ML (SW)", 0.15, "converged phases: <f> has slope 1 for epsilon < 1e-4 "
                                        "(isolated jumps: the points with f > 0.5 fall by 10 per "
                                        "decade), so beta = 0 there; the slope over epsilon > "
                                        "3e-4 gives beta of about 0.1, near the paper's 0.15; "
                                        "the printed parameters also miss the paper's omega0 "
                                        "by 0.41%"),
    ("ml_elliptic", "ML (E)", 0.31, "heavy tails: a few of 10^4 points carry most of <f> at "
                                    "small epsilon, so beta is barely an estimate"),
    ("fitzhugh_rinzel", "FR (E)", 0.62, "the paper's T = 4000 does not converge the phases; "
                                        "beta grows with the horizon (horizon study, rtol 1e-8: "
                                        "0.62 at T = 4000, 0.76 at 12000, 0.79 at 24000)"),
]

JOBS: list[Job] = [
    # II: cycles and phase portraits
    *[Job(f"cycle:{c}", "II", "cycle", f"configs/{c}.toml") for c in
      ("vdp", "lorenz", "mezic_map", "fig1b_map")],
    *[Job(f"cycle:{m}", "II", "cycle", f"configs/psc_{m}.toml") for m, *_ in _BURSTING],
    Job("phase:fig1a", "II", "phase", "configs/vdp.toml",
        caption="Fig. 1(a): Van der Pol, asymptotic phase and 5 isochrons"),
    Job("phase:fig1b", "II", "phase", "configs/fig1b_map.toml",
        caption="Fig. 1(b): the map of Mezić & Banaszuk, phase and 2 isochrons"),
    Job("phase:fig2a", "II", "phase", "configs/lorenz_y50.toml",
        caption="Fig. 2(a): Lorenz, cross-section y = 50"),
    Job("phase:fig2b", "II", "phase", "configs/lorenz_x25.toml",
        caption="Fig. 2(b): Lorenz, cross-section x = 25"),
    Job("phase:fig2c", "II", "phase", "configs/lorenz_z319.toml",
        caption="Fig. 2(c): Lorenz, cross-section z = 319"),
    Job("phase:fig2d", "II", "phase", "configs/lorenz_closeup.toml",
        caption="Fig. 2(d): Lorenz, close-up of the fractal phaseless set"),
    Job("phase:fig5a", "II", "phase", "configs/mezic_map.toml",
        caption="Fig. 5(a): the map of eq. (discrete_map)"),
    Job("phase:fig5b", "II", "phase", "configs/mezic_map_closeup.toml",
        caption="Fig. 5(b): close-up, self-similar patterns"),
    Job("phase:fig6", "II", "phase", "configs/mezic_map_line.toml",
        caption="Fig. 6: the map along x = 2 (resolution 6.67e-8)"),
    # III
    Job("trajectories:fig3", "III", "trajectories", "configs/lorenz_split.toml",
        caption="Fig. 3: two Lorenz trajectories 2e-4 apart, different asymptotic phases"),
    Job("ftle:fig4", "III", "ftle", "configs/lorenz_z319.toml",
        caption="Fig. 4: Lorenz z = 319, largest FTLE over T = 10, black above 0.25"),
    Job("ftle:fig7", "III", "ftle", "configs/mezic_map.toml",
        caption="Fig. 7: the map, largest FTLE over T = 35, black above 0.1"),
    # IV
    Job("psc:vdp", "IV", "psc", "configs/vdp.toml", caption="Fig. 8: Van der Pol, beta = 0",
        beta_paper=0.0, beta_tol=0.03),
    Job("psc:lorenz", "IV", "psc", "configs/lorenz.toml",
        caption="Figs. 8-9: Lorenz, beta = 0.65, D = 2.65", beta_paper=0.65, beta_tol=0.05),
    *[Job(f"psc:mezic_x{x}", "IV", "psc", f"configs/psc_mezic_map_x{x}.toml",
          caption=f"Fig. 10: the map on x = {x}", beta_paper=0.0, beta_tol=0.05,
          explained="the small-epsilon slope is near but below 1 (full size: beta 0.03-0.2); "
                    "with g = y, discontinuous on the circle, <f> at epsilon < 1e-8 mixes an "
                    "O(epsilon/T) term with rare jumps; not investigated further")
      for x in (2, 10, 100, 1000)],
    Job("psc:fig1b_map", "IV", "psc", "configs/psc_fig1b_map.toml",
        caption="Fig. 10: the map of Fig. 1(b)", beta_paper=0.0, beta_tol=0.05),
    # V: both the converged default and the paper's settings
    *[Job(f"psc:{m}", "V", "psc", f"configs/psc_{m}.toml", caption=f"Fig. 11: {label}",
          beta_paper=b, beta_tol=0.1, explained=why) for m, label, b, why in _BURSTING],
    *[Job(f"psc:{m}:paper", "V", "psc", f"configs/psc_{m}.toml", profile="paper",
          beta_paper=b, beta_tol=0.1, explained=why if m == "ml_elliptic" else "")
      for m, label, b, why in _BURSTING],
    Job("prc:fig12", "V", "prc", "configs/prc_ml_elliptic.toml",
        caption="Fig. 12: finite PRC of ML (E), 1 mV along V; its graph has dimension 1 + β"),
    # Issue 10: is beta settled in T and n_pt, and independent of the set A?
    Job("study:lorenz_segments", "IV", "study", "configs/study_lorenz_segments.toml",
        caption="Lorenz: beta on four sets A (the paper's, a shifted one, two placed "
                "automatically); Sec. IV claims beta does not depend on A",
        beta_paper=0.65, beta_tol=0.05, paper_setting=1.0),
    Job("study:fitzhugh_rinzel_horizon", "V", "study",
        "configs/study_fitzhugh_rinzel_horizon.toml",
        caption="FR (E): beta against the horizon T (the paper's 0.62 is at T = 4000)",
        beta_paper=0.62, beta_tol=0.1, paper_setting=4000.0),
    Job("study:fitzhugh_rinzel_segments", "V", "study",
        "configs/study_fitzhugh_rinzel_segments.toml",
        caption="FR (E): beta on three sets A at T = 12000"),
    Job("study:ml_elliptic_size", "V", "study", "configs/study_ml_elliptic_size.toml",
        caption="ML (E): beta against n_pt, with the heavy-tail diagnostics",
        beta_paper=0.31, beta_tol=0.1, paper_setting=10000.0,
        explained="heavy tails: at small epsilon a few sample points carry most of <f>"),
    # Appendix D: one draw of 100 neurons per model, as in the paper
    Job("network:fig13", "D", "network", "configs/network_bursting.toml",
        caption="Fig. 13: phase errors of six networks of bursting neurons"),
]

