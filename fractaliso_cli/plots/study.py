"""Study figures: β against the setting with error bars and the paper's value, the ⟨f⟩ curves
of every level, and the placement map of proposed sets A."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_XLABEL = {"horizon": "horizon T", "rtol": "rtol", "sample_size": r"$n_{pt}$",
           "segments": "set A"}


def plot_study(res, *, title: str | None = None):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.5, 4.3))
    x = res.settings
    betas, errs = res.betas, res.errors
    sub = np.array([lv.sensitivity.tails.alpha_subset_stderr if lv.sensitivity.tails
                    else np.nan for lv in res.levels])
    ax.errorbar(x, betas, yerr=errs, fmt="o-", color="tab:red", capsize=3,
                label="β ± bootstrap error")
    ax.errorbar(x, betas, yerr=sub, fmt="none", ecolor="0.4", capsize=6, lw=0.8,
                label="± error from 4 interleaved subsets of A")
    ex = res.horizon.get("extrapolation", {}) if res.kind == "horizon" else {}
    if "beta_inf" in ex:
        tt = np.geomspace(x.min(), x.max() * 4, 100)
        ax.plot(tt, ex["beta_inf"] - ex["c"] * tt ** (-ex["p"]), color="tab:blue", lw=0.9,
                label=f"β∞ − c T^(−p), p = {ex['p']:.2f}")
        ax.axhspan(*ex["interval"], color="tab:blue", alpha=0.12,
                   label=f"β∞ = {ex['beta_inf']:.3f} ± {ex['stderr']:.3f} (profile)")
    if res.reference_beta is not None:
        ax.axhline(res.reference_beta, color="black", ls="--", lw=0.9,
                   label=f"paper β = {res.reference_beta:.2f}")
    if res.kind == "segments":
        ax.set_xticks(x, [lv.label.split(":")[0] for lv in res.levels])
    elif res.kind in ("sample_size", "rtol") or x.max() / x.min() > 4:
        ax.set_xscale("log")
    ax.set_xlabel(_XLABEL[res.kind])
    ax.set_ylabel(r"$\beta = 1 - \alpha$")
    ax.set_title(res.verdict.text if len(res.verdict.text) < 70 else res.verdict.status,
                 fontsize=9)
    ax.legend(fontsize=7)
    for lv in res.levels:
        s = lv.sensitivity
        bx.loglog(s.epsilon, s.mean_f, "o-", ms=3, lw=0.8,
                  label=f"{lv.label.split(':')[0]}: β = {s.beta:.3f} ± {s.fit.stderr:.3f}")
    bx.set_xlabel(r"$\epsilon$")
    bx.set_ylabel(r"$\langle f\rangle$")
    bx.legend(fontsize=7)
    fig.suptitle(title or f"{res.problem.model.title}: β study ({res.kind})", fontsize=11)
    fig.tight_layout()
    return fig


def plot_placement(found, *, chosen: int = 1, title: str | None = None):
    names = list(found.coords)
    c0, c1 = (found.coords[n] for n in names)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6))
    ax.pcolormesh(c0, c1, found.theta.T, cmap="hsv", vmin=0, vmax=2 * np.pi, shading="auto")
    bx.pcolormesh(c0, c1, found.mask.T, cmap="Greys", shading="auto")
    for k, p in enumerate(found.proposals, 1):
        if p.variable == names[0]:
            xs, ys = [p.start, p.stop], [p.fixed[names[1]]] * 2
        else:
            xs, ys = [p.fixed[names[0]]] * 2, [p.start, p.stop]
        style = dict(color="tab:red", lw=2.5) if k == chosen else dict(color="tab:blue", lw=1.2)
        for a in (ax, bx):
            a.plot(xs, ys, **style)
            a.annotate(str(k), (xs[0], ys[0]), fontsize=8, color=style["color"],
                       xytext=(2, 2), textcoords="offset points")
    for a, t in ((ax, "coarse phase field"), (bx, "high-phase-variation set")):
        a.set_xlabel(names[0])
        a.set_ylabel(names[1])
        a.set_title(t, fontsize=10)
    fig.suptitle(title or f"{found.problem.model.title}: proposed sets A (best: "
                 f"{found.proposals[chosen - 1].describe()})", fontsize=9)
    fig.tight_layout()
    return fig
