"""FTLE fields (Figs. 4 and 7) and the diverging Lorenz pair (Fig. 3)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .phase import phase_colorbar  # noqa: E402

TWO_PI = 2.0 * math.pi


def _field(ax, xs, ys, values, **kw):
    return ax.pcolormesh(xs, ys, values.T, shading="nearest", rasterized=True, **kw)


def plot_ftle(res, *, phase: dict | None = None, orbit: np.ndarray | None = None,
              title: str | None = None):
    """The FTLE field, the paper's thresholded view (black above the threshold), and, when
    ``phase`` (coords and phase of a phase result on the same grid) is given, the phase with
    the high-FTLE region outlined, so the two can be compared."""
    names = list(res.coords)
    panels = 1 + (res.threshold is not None) + (phase is not None)
    fig, axes = plt.subplots(1, panels, figsize=(5.6 * panels, 4.6), squeeze=False)
    axes = axes[0]
    fixed = ", ".join(f"{k} = {v:g}" for k, v in res.fixed.items())
    unit = "iterations" if res.model.kind == "map" else ""
    if len(names) == 1:
        ax = axes[0]
        ax.plot(res.coords[names[0]], res.ftle, ".", ms=1.5, color="black")
        if res.threshold is not None:
            ax.axhline(res.threshold, color="red", ls="--", lw=0.8)
        ax.set_xlabel(names[0])
        ax.set_ylabel("largest FTLE")
    else:
        xs, ys = res.coords[names[0]], res.coords[names[1]]
        ax = axes[0]
        # A few trajectories near the saddles have very large FTLEs: scale to the 99th
        # percentile so that the structure of the field stays visible.
        img = _field(ax, xs, ys, res.ftle, cmap="magma",
                     vmax=float(np.nanpercentile(res.ftle, 99)))
        fig.colorbar(img, ax=ax, label="largest FTLE")
        ax.set_title(f"largest FTLE, T = {res.horizon:g} {unit}", fontsize=10)
        k = 1
        if res.threshold is not None:
            ax = axes[k]
            k += 1
            _field(ax, xs, ys, np.where(res.ftle > res.threshold, 1.0, 0.0), cmap="gray_r",
                   vmin=0, vmax=1)
            ax.set_title(f"FTLE > {res.threshold:g} (black)", fontsize=10)
            if orbit is not None:
                i, j = res.model.index(names[0]), res.model.index(names[1])
                ax.plot(orbit[:, i], orbit[:, j], ".", color="red", ms=0.8)
                ax.set_xlim(xs[0], xs[-1])
                ax.set_ylim(ys[0], ys[-1])
        if phase is not None:
            ax = axes[k]
            img = _field(ax, phase["coords"][0], phase["coords"][1], phase["phase"],
                         cmap="hsv", vmin=0, vmax=TWO_PI)
            phase_colorbar(fig, img, ax)
            level = res.threshold if res.threshold is not None else np.nanpercentile(res.ftle, 90)
            ax.contour(xs, ys, res.ftle.T, levels=[level], colors="black", linewidths=0.7)
            ax.set_title(f"phase, with FTLE = {level:g} outlined", fontsize=10)
        for ax in axes:
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
    where = f" ({fixed})" if fixed else ""
    fig.suptitle(title or f"{res.model.title}: finite-time Lyapunov exponent{where}",
                 fontsize=11)
    fig.tight_layout()
    return fig


def plot_trajectories(res, *, title: str | None = None):
    """The chosen variable of each trajectory against time, labelled with its final phase."""
    model = res.problem.model
    v = model.index(res.variable)
    fig, ax = plt.subplots(figsize=(9.0, 4.0))
    colors = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple"]
    for k, label in enumerate(res.labels):
        ax.plot(res.time, res.states[k, :, v], lw=0.8, color=colors[k % len(colors)],
                label=f"{label}: Θ = {res.phase[k]:.4f} rad")
    ax.set_xlabel("t" if model.kind == "ode" else "iteration")
    ax.set_ylabel(res.variable)
    if len(res.phase) >= 2:
        d = abs(res.phase[0] - res.phase[1]) % TWO_PI
        spread = f"; |ΔΘ| = {min(d, TWO_PI - d):.3f} rad between the first two"
    else:
        spread = ""
    ax.set_title(title or f"{model.title}: trajectories and asymptotic phases{spread}",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
