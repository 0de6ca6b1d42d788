"""Phase portraits like the paper's Figs. 1, 2, 5 (2-D) and 6 (1-D)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..results import PhaseResult  # noqa: E402

TWO_PI = 2.0 * math.pi


def _isochron_field(phase: np.ndarray, theta: float) -> np.ndarray:
    """sin(Θ − θ) where cos(Θ − θ) > 0: its zero set is the isochron I_θ without the
    spurious line that a contour of the wrapped phase draws at the 2π jump."""
    d = phase - theta
    field = np.sin(d)
    field[np.cos(d) <= 0] = np.nan
    return field


def plot_phase(res: PhaseResult, *, title: str | None = None, isochrons: int = 5,
               show_cycle: bool = True, cmap: str = "hsv", markers=(), ax=None):
    """Θ with a cyclic colormap, ``isochrons`` equally spaced level sets and the cycle."""
    model = res.problem.model
    names = list(res.coords)
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 5.2) if len(names) == 2 else (8.0, 3.6))
    else:
        fig = ax.figure
    fixed = ", ".join(f"{k} = {v:g}" for k, v in res.fixed.items())
    if len(names) == 2:
        xs, ys = res.coords[names[0]], res.coords[names[1]]
        img = ax.pcolormesh(xs, ys, res.phase.T, cmap=cmap, vmin=0.0, vmax=TWO_PI,
                            shading="nearest", rasterized=True)
        cb = fig.colorbar(img, ax=ax, ticks=[0, math.pi / 2, math.pi, 3 * math.pi / 2, TWO_PI])
        cb.ax.set_yticklabels(["0", "π/2", "π", "3π/2", "2π"])
        cb.set_label("asymptotic phase Θ")
        for k in range(isochrons):
            theta = TWO_PI * k / isochrons
            ax.contour(xs, ys, _isochron_field(res.phase, theta).T, levels=[0.0], colors="black",
                       linewidths=0.8)
        if show_cycle and res.cycle is not None:
            i, j = model.index(names[0]), model.index(names[1])
            pts = res.cycle.points
            style = dict(color="black", lw=1.4, ls="--")
            if model.kind == "map":
                ax.plot(pts[:, i], pts[:, j], ".", color="black", ms=1.0)
            else:
                closed = np.vstack([pts, pts[:1]])
                ax.plot(closed[:, i], closed[:, j], **style)
            ax.set_xlim(xs[0], xs[-1])
            ax.set_ylim(ys[0], ys[-1])
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
    else:
        xs = res.coords[names[0]]
        ax.plot(xs, res.phase, ",", color="black") if len(xs) > 20_000 else \
            ax.plot(xs, res.phase, ".", color="black", ms=1.5)
        for m in markers:
            ax.axvline(m, color="red", ls="--", lw=0.8)
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(0, TWO_PI)
        ax.set_yticks([0, math.pi, TWO_PI], ["0", "π", "2π"])
        ax.set_xlabel(names[0])
        ax.set_ylabel("Θ")
    where = f" ({fixed})" if fixed else ""
    ax.set_title(title or f"{model.title}: asymptotic phase{where}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_horizon_map(res, *, title: str | None = None):
    """Where the adaptive horizon stopped each trajectory: a picture of where trajectories
    linger near the phaseless set (points that never settled are outlined in black)."""
    names = list(res.coords)
    fig, ax = plt.subplots(figsize=(6.4, 5.2) if len(names) == 2 else (8.0, 3.6))
    if len(names) == 2:
        xs, ys = res.coords[names[0]], res.coords[names[1]]
        img = ax.pcolormesh(xs, ys, res.horizon.T, cmap="viridis", shading="nearest",
                            rasterized=True)
        fig.colorbar(img, ax=ax, label="horizon used")
        unsettled = (res.converged == 0).astype(float)
        if unsettled.any():
            ax.contour(xs, ys, unsettled.T, levels=[0.5], colors="black", linewidths=0.6)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
    else:
        xs = res.coords[names[0]]
        ax.plot(xs, res.horizon, ".", ms=2, color="black")
        ax.set_xlabel(names[0])
        ax.set_ylabel("horizon used")
    ax.set_title(title or f"{res.problem.model.title}: adaptive horizon "
                 f"(settle to {res.problem.settle_tol:g} rad)", fontsize=10)
    fig.tight_layout()
    return fig
