"""The paper's quantities and figures, each tied to a shipped config and a command.

A job names the paper's value it is compared with by key (``paper``: an entry of
``fractaliso_cli/paper.py``) and the tolerance its method allows beyond N_SIGMA standard errors
(``tol``).  Where the project has measured that the tool's number differs from the paper's, the
row's band comes from that stored measurement instead (``reproduce/evidence.json``, keyed by
row id): the report then says "differs from the paper" and still fails if the number leaves
its band.  No number of the paper is typed here.
"""

from __future__ import annotations

from dataclasses import dataclass

SECTIONS = {
    "II": "II. Phase functions and isochrons (Figs. 1, 2, 5, 6)",
    "III": "III. Phase sensitivity and finite-time Lyapunov exponents (Figs. 3, 4, 7)",
    "IV": "IV. Phase sensitivity coefficient and fractal dimension (Figs. 8, 9, 10)",
    "V": "V. Bursting neurons (Figs. 11, 12)",
    "D": "Appendix D. Network reliability (Fig. 13, Tables III-IV)",
    "R": "Phase reduction beyond the paper: Stuart-Landau against its closed forms",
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
    # the paper's value this job's main row is compared with (a key of paper.PAPER) and the
    # tolerance the method allows beyond N_SIGMA standard errors
    paper: str | None = None
    tol: float = 0.05
    # study rows: the setting (T, n_pt, or set A's index) at which the paper's value applies;
    # None with ``paper`` set: every level (the paper's claim holds for all of them)
    paper_setting: float | None = None
    # jobs whose results in the same --out this one reads (run first; a change reruns it)
    needs: tuple[str, ...] = ()
    # the closed forms its rows are compared with (a model of fractaliso_cli/closed_forms.py)
    closed_form: str | None = None


_BURSTING = ("ml_parabolic", "plant", "hindmarsh_rose", "ml_square_wave", "ml_elliptic",
             "fitzhugh_rinzel")
_LABEL = {"ml_parabolic": "ML (P)", "plant": "Plant (P)", "hindmarsh_rose": "HR (SW)",
          "ml_square_wave": "ML (SW)", "ml_elliptic": "ML (E)", "fitzhugh_rinzel": "FR (E)"}

JOBS: list[Job] = [
    # II: cycles and phase portraits
    *[Job(f"cycle:{c}", "II", "cycle", f"configs/{c}.toml") for c in
      ("vdp", "lorenz", "mezic_map", "fig1b_map")],
    *[Job(f"cycle:{m}", "II", "cycle", f"configs/psc_{m}.toml") for m in _BURSTING],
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
        caption="Fig. 6: the map along x = 2 (resolution 6.67e-8)", paper="delta_star:fig6"),
    # III
    Job("trajectories:fig3", "III", "trajectories", "configs/lorenz_split.toml",
        caption="Fig. 3: two Lorenz trajectories 2e-4 apart, different asymptotic phases"),
    Job("ftle:fig4", "III", "ftle", "configs/lorenz_z319.toml",
        caption="Fig. 4: Lorenz z = 319, largest FTLE over T = 10, black above 0.25"),
    Job("ftle:fig7", "III", "ftle", "configs/mezic_map.toml",
        caption="Fig. 7: the map, largest FTLE over T = 35, black above 0.1"),
    # IV
    Job("psc:vdp", "IV", "psc", "configs/vdp.toml", caption="Fig. 8: Van der Pol",
        paper="beta:vdp", tol=0.03),
    Job("psc:lorenz", "IV", "psc", "configs/lorenz.toml", caption="Figs. 8-9: Lorenz",
        paper="beta:lorenz", tol=0.05),
    *[Job(f"psc:mezic_x{x}", "IV", "psc", f"configs/psc_mezic_map_x{x}.toml",
          caption=f"Fig. 10: the map on x = {x}, g = exp(2 pi i y)", paper="beta:mezic_map",
          tol=0.05) for x in (2, 10, 100, 1000)],
    *[Job(f"psc:mezic_x{x}:paper", "IV", "psc", f"configs/psc_mezic_map_x{x}.toml",
          caption=f"Fig. 10: the map on x = {x}, g = y", profile="paper",
          paper="beta:mezic_map", tol=0.05) for x in (2, 10, 100, 1000)],
    Job("psc:fig1b_map", "IV", "psc", "configs/psc_fig1b_map.toml",
        caption="Fig. 10: the map of Fig. 1(b)", paper="beta:fig1b_map", tol=0.05),
    # V: both the converged default and the paper's settings
    *[Job(f"psc:{m}", "V", "psc", f"configs/psc_{m}.toml", caption=f"Fig. 11: {_LABEL[m]}",
          paper=f"beta:{m}", tol=0.1) for m in _BURSTING],
    *[Job(f"psc:{m}:paper", "V", "psc", f"configs/psc_{m}.toml", profile="paper",
          caption=f"Fig. 11: {_LABEL[m]}", paper=f"beta:{m}", tol=0.1) for m in _BURSTING],
    Job("prc:fig12", "V", "prc", "configs/prc_ml_elliptic.toml",
        caption="Fig. 12: finite PRC of ML (E), 1 mV along V; its graph has dimension 1 + β",
        paper="dimension:fig12", tol=0.1, needs=("psc:ml_elliptic",)),
    # Is beta settled in T and n_pt, and independent of the set A?
    Job("study:lorenz_segments", "IV", "study", "configs/study_lorenz_segments.toml",
        caption="Lorenz: beta on four sets A (the paper's, a shifted one, two placed "
                "automatically); Sec. IV claims beta does not depend on A",
        paper="beta:lorenz", tol=0.05, paper_setting=None),
    Job("study:fitzhugh_rinzel_horizon", "V", "study",
        "configs/study_fitzhugh_rinzel_horizon.toml",
        caption="FR (E): beta against the horizon T (the paper's is at T = 4000)",
        paper="beta:fitzhugh_rinzel", tol=0.1, paper_setting=4000.0),
    Job("study:fitzhugh_rinzel_segments", "V", "study",
        "configs/study_fitzhugh_rinzel_segments.toml",
        caption="FR (E): beta on three sets A at T = 12000"),
    Job("study:ml_elliptic_size", "V", "study", "configs/study_ml_elliptic_size.toml",
        caption="ML (E): beta against n_pt, with the heavy-tail diagnostics",
        paper="beta:ml_elliptic", tol=0.1, paper_setting=10000.0,
        needs=("psc:ml_elliptic",)),  # its phases, reused (study.reuse)
    # Appendix D: one draw of 100 neurons per model, as in the paper
    Job("network:fig13", "D", "network", "configs/network_bursting.toml",
        caption="Fig. 13: phase errors of six networks of bursting neurons"),
    # R: the phase reduction of a model with closed forms (not in the paper)
    *[Job(f"{c}:stuart_landau", "R", c, "configs/reduction_stuart_landau.toml",
          caption=f"Stuart-Landau: {what}", closed_form="stuart_landau")
      for c, what in (("cycle", "omega0 and the Floquet exponent"),
                      ("prc", "the infinitesimal PRC by both methods"),
                      ("isostable", "the slowest isostable coordinate and its eigenvalue"))],
]

BY_ID = {j.id: j for j in JOBS}


@dataclass(frozen=True)
class Overlay:
    """A figure of the paper that overlays the ⟨f⟩(ε) curves of several psc jobs (drawn as
    `fractaliso overlay` draws it, into ``file`` in --out)."""

    id: str
    section: str
    caption: str
    jobs: tuple[str, ...]
    file: str


OVERLAYS: list[Overlay] = [
    Overlay("overlay:fig10", "IV", "Fig. 10: ⟨f⟩(ε) of the maps, with their slopes α",
            tuple(f"psc:mezic_x{x}" for x in (2, 10, 100, 1000)) + ("psc:fig1b_map",),
            "fig10_overlay.png"),
    Overlay("overlay:fig11", "V", "Fig. 11: ⟨f⟩(ε) of the bursting neurons, with their "
            "slopes α", tuple(f"psc:{m}" for m in _BURSTING), "fig11_overlay.png"),
]
