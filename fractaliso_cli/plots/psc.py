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
    resolvable = getattr(s, "resolvable", 0.0)
    if resolvable > s.epsilon[0]:
        ax.axvspan(s.epsilon[0] / 1.5, resolvable, color="tab:orange", alpha=0.15, zorder=0,
                   label="not resolved in double precision")
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\langle f(x,\epsilon)\rangle_{A\cap B}$")
    ref = f", paper {res.reference_beta:.2f}" if res.reference_beta is not None else ""
    ax.set_title(fr"$\beta = 1-\alpha$ = {s.beta:.3f} ± {s.fit.stderr:.3f}{ref}", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")

    ax = axes[1]
    empty = []
    for k, d in enumerate(s.delta_theta):
        frac = s.frac_above[k]
        ok = frac > 0
        if not ok.any():
            empty.append(d)
            continue
        line, = ax.loglog(s.epsilon[ok], frac[ok], "s", ms=4,
                          label=fr"$\delta\theta$ = {d:g}")
        fm = s.fits_mdelta[k]
        if np.isfinite(fm.slope):
            e = s.epsilon[fm.lo:fm.hi + 1]
            ax.loglog(e, np.exp(fm.intercept) * e ** fm.slope, "-", color=line.get_color(),
                      lw=1.0, label=fr"slope {fm.slope:.3f} ± {fm.stderr:.3f}")
    if empty:
        ax.text(0.5, 0.5 if len(empty) == len(s.delta_theta) else 0.08,
                no_point_moved(empty), transform=ax.transAxes, ha="center", va="center",
                fontsize=9, wrap=True)
    if len(empty) == len(s.delta_theta):
        ax.set_xscale("log")
        ax.set_xlim(s.epsilon[0], s.epsilon[-1])
        ax.set_yticks([])
    else:
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\mu(M_{\delta\theta}(\epsilon))$ (fraction of A)")
    ax.set_title("second estimator (eq. sensitivity)", fontsize=10)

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


def no_point_moved(delta_theta) -> str:
    """What the second estimator's panel says when no sample point's phase moved by more
    than δθ (μ(M_δθ(ε)) = 0 at every ε of the run)."""
    values = ", ".join(f"{d:g}" for d in delta_theta)
    return f"no point moved by more than δθ = {values} rad\nat these ε"


def _short_labels(labels: list[str]) -> tuple[list[str], str]:
    """Labels without the part after ": " that all of them share (returned second), so that a
    legend names each curve once: ["ML (E): psc (Fig. 11)", "FR (E): psc (Fig. 11)"] gives
    ["ML (E)", "FR (E)"] and "psc (Fig. 11)"."""
    tails = {lab.split(": ", 1)[1] if ": " in lab else None for lab in labels}
    if len(labels) > 1 and len(tails) == 1 and None not in tails:
        return [lab.split(": ", 1)[0] for lab in labels], tails.pop()
    return list(labels), ""


def _spread(y: np.ndarray, gap: float, lo: float, hi: float) -> np.ndarray:
    """Positions as close to ``y`` as possible, at least ``gap`` apart, kept in [lo, hi]."""
    order = np.argsort(y)
    out = np.asarray(y, dtype=float)[order].copy()
    for k in range(1, len(out)):
        out[k] = max(out[k], out[k - 1] + gap)
    if len(out) and out[-1] > hi:
        out -= out[-1] - hi
        for k in range(len(out) - 2, -1, -1):
            out[k] = min(out[k], out[k + 1] - gap)
    if len(out) and out[0] < lo:
        out += lo - out[0]
    res = np.empty_like(out)
    res[order] = out
    return res


def plot_overlay(curves: list[dict], *, title: str | None = None, normalise: bool = True):
    """Several ⟨f⟩(ε) curves in one log-log figure, as in Figs. 10 and 11: one legend entry per
    curve (its label and β), its slope α written at its right end (labels nudged apart so they
    never overlap), filled markers over the fitted range of ε.  ``normalise`` divides each curve
    by its value at the smallest ε so that the slopes are comparable (the paper's Fig. 11
    stacks the models the same way)."""
    fig, ax = plt.subplots(figsize=(7.6, 5.2))
    names, common = _short_labels([c["label"] for c in curves])
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ends = []
    for n, (c, name) in enumerate(zip(curves, names)):
        color = colors[n % len(colors)]
        eps, mf = np.asarray(c["epsilon"], dtype=float), np.asarray(c["mean_f"], dtype=float)
        good = np.isfinite(mf) & (mf > 0)
        scale = mf[good][0] if normalise and good.any() else 1.0
        paper = f" (paper {c['beta_paper']:.2f})" if c.get("beta_paper") is not None else ""
        ax.loglog(eps[good], mf[good] / scale, "-", lw=0.9, color=color,
                  label=f"{name}: β = {c['beta']:.2f} ± {c['alpha_stderr']:.2f}{paper}")
        lo, hi = c["fit_range"]
        fit = good & (eps >= lo * (1 - 1e-9)) & (eps <= hi * (1 + 1e-9))
        ax.loglog(eps[good & ~fit], mf[good & ~fit] / scale, "o", ms=3.5, mfc="white",
                  mec=color, mew=0.8)
        ax.loglog(eps[fit], mf[fit] / scale, "o", ms=3.5, color=color)
        if good.any():
            k = np.flatnonzero(good)[-1]
            ends.append((eps[k], mf[k] / scale, f"α = {c['alpha']:.2f}", color))
    ax.set_xlabel(r"$\epsilon$")
    ax.set_ylabel(r"$\langle f\rangle$" + (" (normalised)" if normalise else ""))
    head = f"{common}: " if common else "phase sensitivity: "
    ax.set_title(title or f"{head}slopes α of ln⟨f⟩ against ln ε (filled: fitted range)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    if ends:
        # Room on the right for the slope labels: a fifth of the decades shown.
        x0, x1 = ax.get_xlim()
        ax.set_xlim(x0, x1 * (x1 / x0) ** 0.2)
        ax.set_ylim(*ax.get_ylim())
    fig.tight_layout()
    if ends:
        fontsize = 8
        to_px = ax.transData.transform
        anchors = np.array([to_px((x, y)) for x, y, _, _ in ends])
        box = ax.get_window_extent()
        gap = 1.35 * fontsize * fig.dpi / 72.0
        ys = _spread(anchors[:, 1], gap, box.y0 + gap / 2, box.y1 - gap / 2)
        for (x, y, text, color), (_, y_px), y_new in zip(ends, anchors, ys):
            dy = (y_new - y_px) * 72.0 / fig.dpi
            ax.annotate(text, (x, y), textcoords="offset points", xytext=(8, dy),
                        va="center", ha="left", fontsize=fontsize, color=color,
                        arrowprops=dict(arrowstyle="-", lw=0.6, color=color,
                                        shrinkA=0, shrinkB=2))
    return fig
