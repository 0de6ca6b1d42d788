"""The limit cycle or invariant circle found by `fractaliso cycle`."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_cycle(model, cycle, *, title: str | None = None):
    """The cycle in the plane of the first two variables (its phase-0 point marked) and every
    variable against the phase θ on it."""
    pts, theta = np.asarray(cycle.points), np.asarray(cycle.phases)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 4.2))
    if pts.shape[1] >= 2:
        ax.plot(pts[:, 0], pts[:, 1], "." if model.kind == "map" else "-", color="black",
                ms=1.5, lw=1.0)
        ax.plot(pts[0, 0], pts[0, 1], "o", color="tab:red", ms=5, label="θ = 0")
        ax.set_xlabel(model.variables[0])
        ax.set_ylabel(model.variables[1])
        ax.legend(fontsize=8, loc="best")
    else:
        ax.set_axis_off()
    for i, name in enumerate(model.variables):
        bx.plot(theta, pts[:, i], ".", ms=1.5, label=name) if model.kind == "map" else \
            bx.plot(theta, pts[:, i], lw=0.9, label=name)
    bx.set_xlabel(r"$\theta$ [rad]")
    bx.set_xlim(0, 2 * np.pi)
    bx.legend(fontsize=8, loc="best")
    what = "invariant circle" if model.kind == "map" else "limit cycle"
    unit = "iterations" if model.kind == "map" else "time units"
    fig.suptitle(title or f"{model.title}: {what}, T0 = {cycle.period:.10g} {unit}, "
                 f"ω0 = {cycle.omega0:.10g}", fontsize=10)
    fig.tight_layout()
    return fig
