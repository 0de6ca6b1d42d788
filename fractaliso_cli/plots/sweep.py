"""A quantity against a model parameter: T0 and ω0 (cycle), β (psc), or the phase fields."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TWO_PI = 2.0 * math.pi


def plot_sweep(res, *, title: str | None = None):
    p, x = res.parameter, res.values
    ok = res.status == 0
    if res.of == "cycle":
        modulus = res.data.get("floquet_modulus")
        floquet = modulus is not None and bool(np.isfinite(modulus[ok]).any())
        fig, axes = plt.subplots(2 + floquet, 1, sharex=True, figsize=(6.4, 5.0 + 2.2 * floquet))
        a1, a2 = axes[0], axes[1]
        a1.plot(x[ok], res.data["period"][ok], "o-", color="black", ms=3)
        a1.set_ylabel("period T0")
        a2.plot(x[ok], res.data["omega0"][ok], "o-", color="tab:blue", ms=3)
        a2.set_ylabel("ω0")
        axes[-1].set_xlabel(p)
        if floquet:
            _floquet_panel(axes[2], x[ok], modulus[ok])
        a1.set_title(title or f"{res.model}: the cycle against {p}", fontsize=10)
    elif res.of == "psc":
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        ax.errorbar(x[ok], res.data["beta"][ok], yerr=2 * res.data["beta_stderr"][ok],
                    fmt="o-", color="black", ms=3, capsize=2, label="β ± 2 s.e.")
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.set_xlabel(p)
        ax.set_ylabel("β = 1 − α")
        ax.legend(frameon=False)
        ax.set_title(title or f"{res.model}: phase sensitivity against {p}", fontsize=10)
    else:
        k = len(x)
        cols = min(k, 4)
        rows = math.ceil(k / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.6 * rows), squeeze=False)
        names = list(res.coords)
        for i, ax in enumerate(axes.flat):
            if i >= k:
                ax.axis("off")
                continue
            field = res.data["phase"][i]
            if len(names) == 2:
                ax.pcolormesh(res.coords[names[0]], res.coords[names[1]], field.T, cmap="hsv",
                              vmin=0, vmax=TWO_PI, shading="nearest", rasterized=True)
                ax.set_xlabel(names[0], fontsize=8)
                ax.set_ylabel(names[1], fontsize=8)
            else:
                ax.plot(res.coords[names[0]], field, ".", color="black", ms=1.5)
                ax.set_ylim(0, TWO_PI)
            ax.set_title(f"{p} = {x[i]:g}", fontsize=9)
            ax.tick_params(labelsize=7)
        fig.suptitle(title or f"{res.model}: asymptotic phase against {p}", fontsize=10)
    fig.tight_layout()
    return fig


def _floquet_panel(ax, x, modulus) -> None:
    """|μ_2|, the leading non-trivial Floquet multiplier's modulus, against the parameter (log
    scale), with |μ| = 1 (the stability boundary) dashed: a crossing is a stability change."""
    ax.semilogy(x, modulus, "o-", color="tab:red", ms=3)
    ax.axhline(1.0, color="gray", ls="--", lw=0.8)
    ax.set_ylabel("|μ2| (Floquet)")
