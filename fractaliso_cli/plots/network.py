"""Network reliability figures like the paper's Fig. 13: (a) mean and maximum phase errors per
model (over every neuron and pulse size), (b) the fraction of neurons whose error exceeds each
threshold; models in the result's order (sorted by β by default), the paper's values marked."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_network(res, *, title: str | None = None):
    from ..paper import NETWORK_MAX, NETWORK_MEAN, paper_row

    ms = res.members
    labels = [m.label + (f"\nβ = {m.beta:.2f}" if m.beta is not None else "") for m in ms]
    x = np.arange(len(ms))
    fig, axes = plt.subplots(1, 2, figsize=(max(9.0, 1.9 * len(ms) + 3), 4.6))

    ax = axes[0]
    w = 0.38
    for off, name, per_rep, table, color in (
            (-w / 2, "mean", res.overall_mean(), NETWORK_MEAN, "tab:blue"),
            (w / 2, "maximum", res.overall_max(), NETWORK_MAX, "tab:red")):
        with np.errstate(all="ignore"):
            med = np.median(per_rep, axis=1)
            lo, hi = np.min(per_rep, axis=1), np.max(per_rep, axis=1)
        floor = 1e-12
        ax.bar(x + off, np.maximum(med, floor), w, color=color, alpha=0.8, label=name,
               bottom=0)
        if res.repetitions > 1:
            ax.errorbar(x + off, med, yerr=[med - lo, hi - med], fmt="none", ecolor="k",
                        lw=0.8, capsize=2)
        paper = np.array([np.nan if paper_row(table, m.model, None) is None else
                          paper_row(table, m.model, None) for m in ms])
        if np.any(np.isfinite(paper)):
            ax.plot(x + off, paper, "k_", ms=14, mew=2,
                    label="paper (Appendix D)" if name == "mean" else None)
    ax.set_yscale("log")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel(r"phase error $\Delta\theta$ [rad]")
    ax.set_title("(a) mean and maximum phase error (all neurons and pulse sizes)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")

    ax = axes[1]
    fr = res.overall_frac_above()
    with np.errstate(all="ignore"):
        med = np.median(fr, axis=1)
    k = len(res.thresholds)
    w = 0.8 / k
    for t, thr in enumerate(res.thresholds):
        ax.bar(x - 0.4 + w * (t + 0.5), med[:, t], w, label=fr"$\Delta\theta > {thr:g}$")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("fraction of neurons")
    ax.set_title("(b) fraction of neurons above each threshold", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")

    n_rep = f", median of {res.repetitions} draws" if res.repetitions > 1 else ""
    fig.suptitle(title or f"Network of {res.neurons} neurons: common pulse "
                 f"{', '.join(f'{f:g}' for f in res.pulse_fractions)} × V_range, noise "
                 f"σ = {res.noise:g} × V_range{n_rep}", fontsize=10)
    fig.tight_layout()
    return fig
