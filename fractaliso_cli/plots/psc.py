"""Sensitivity figures like the paper's Figs. 8–11: ln⟨f⟩ against ln ε with the fitted slope."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_psc(res, *, title: str | None = None):
    """Three panels: ⟨f⟩(ε) with the fit (estimator i), μ(M_δθ(ε)) (estimator ii), and the
    infinitesimal coefficient 1 − d ln⟨f⟩/d ln ε (eq. inf_phase_sens_coeff)."""
    s = res.sensitivity
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.2))
    ax = axes[0]
    ax.loglog(s.epsilon, s.mean_f, "o", color="tab:red", ms=4, label=r"$\langle f\rangle$")
    if np.isfinite(s.fit.slope):
        sel = slice(s.fit.lo, s.fit.hi + 1)
        e = s.epsilon[sel]
        ax.loglog(e, np.exp(s.fit.intercept) * e ** s.fit.slope, "-", color="black", lw=1.2,
                  label=fr"slope $\alpha$ = {s.fit.slope:.3f} ± {s.fit.stderr:.3f}")
        ax.axvspan(e[0], e[-1], color="0.92", zorder=0)
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\langle f(x,\epsilon)\rangle_{A\cap B}$")
    ref = f", paper {res.reference_beta:.2f}" if res.reference_beta is not None else ""
    ax.set_title(fr"$\beta = 1-\alpha$ = {s.beta:.3f} ± {s.fit.stderr:.3f}{ref}", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")

    ax = axes[1]
    for k, d in enumerate(s.delta_theta):
        frac = s.frac_above[k]
        ok = frac > 0
        line, = ax.loglog(s.epsilon[ok], frac[ok], "s", ms=4,
                          label=fr"$\delta\theta$ = {d:g}")
        fm = s.fits_mdelta[k]
        if np.isfinite(fm.slope):
            e = s.epsilon[fm.lo:fm.hi + 1]
            ax.loglog(e, np.exp(fm.intercept) * e ** fm.slope, "-", color=line.get_color(),
                      lw=1.0, label=fr"slope {fm.slope:.3f} ± {fm.stderr:.3f}")
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\mu(M_{\delta\theta}(\epsilon))$ (fraction of A)")
    ax.set_title("second estimator (eq. sensitivity)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")

    ax = axes[2]
    ax.semilogx(s.eps_mid, s.infinitesimal, "o-", color="tab:blue", ms=3)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$1 - d\ln\langle f\rangle / d\ln\epsilon$")
    ax.set_title("infinitesimal sensitivity coefficient", fontsize=10)
    fig.suptitle(title or f"{res.problem.model.title}: phase sensitivity "
                 f"(n_pt = {s.n_total}, {s.n_valid} in the basin)", fontsize=11)
    fig.tight_layout()
    return fig


def plot_overlay(curves: list[dict], *, title: str | None = None, normalise: bool = True):
    """Several ⟨f⟩(ε) curves in one log-log figure with their slopes α written on them, as in
    Figs. 10 and 11.  ``normalise`` divides each curve by its value at the smallest ε so that
    the slopes are comparable (the paper's Fig. 11 stacks the models the same way)."""
    fig, ax = plt.subplots(figsize=(7.2, 5.2))
    for c in curves:
        eps, mf = np.asarray(c["epsilon"]), np.asarray(c["mean_f"])
        scale = mf[np.isfinite(mf) & (mf > 0)][0] if normalise else 1.0
        paper = f", paper β = {c['beta_paper']:.2f}" if c.get("beta_paper") is not None else ""
        line, = ax.loglog(eps, mf / scale, "o-", ms=3, lw=0.8,
                          label=f"{c['label']}: β = {c['beta']:.2f} ± {c['alpha_stderr']:.2f}"
                                f"{paper}")
        lo, hi = c["fit_range"]
        sel = (eps >= lo * (1 - 1e-9)) & (eps <= hi * (1 + 1e-9))
        if sel.any():
            k = np.flatnonzero(sel)[len(np.flatnonzero(sel)) // 2]
            ax.annotate(f"{c['alpha']:.2f}", (eps[k], mf[k] / scale), textcoords="offset points",
                        xytext=(4, 6), fontsize=8, color=line.get_color())
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\langle f\rangle$" + (" (normalised)" if normalise else ""))
    ax.set_title(title or "phase sensitivity: slopes α of ln⟨f⟩ against ln ε", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig
