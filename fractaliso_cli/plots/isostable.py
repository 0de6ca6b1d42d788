"""The slowest isostable coordinate ψ: its level sets (isostables) over the isochrons, and its
estimated error."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import AsinhNorm, LogNorm  # noqa: E402

from .phase import _frame, _isochrons_and_cycle  # noqa: E402

ISOSTABLES = 9
"""Level sets of ψ drawn: ψ = 0 (the cycle) and four on either side."""
COLOUR_QUANTILE = 0.98
"""The colours saturate at this quantile of |ψ| (ψ diverges at the phaseless set)."""


def _levels(psi: np.ndarray) -> np.ndarray:
    """Symmetric levels of ψ spread over its quantiles (ψ grows without bound towards the
    phaseless set, so equal spacing would crowd one corner)."""
    mag = np.abs(psi[np.isfinite(psi)])
    if mag.size == 0 or mag.max() == 0:
        return np.array([0.0])
    side = np.unique(np.quantile(mag, np.linspace(0.15, 0.9, ISOSTABLES // 2)))
    side = side[side > 0]
    return np.concatenate([-side[::-1], [0.0], side])


def plot_isostable(res, *, title: str | None = None, isochrons: int = 5,
                   show_cycle: bool = True):
    """ψ (diverging colours, asinh scale) with its level sets in black over ``isochrons``
    isochrons (grey) and the cycle, the levels ticked on the colour bar; beside it the
    estimated error of ψ on a log scale.  A line: ψ and its estimated error along it."""
    ph = res.phase
    model = ph.problem.model
    names = list(ph.coords)
    psi = res.psi
    finite = np.isfinite(psi)
    scale = float(np.median(np.abs(psi[finite]))) if finite.any() else 1.0
    error = np.abs(res.psi_error)
    heading = (f"λ = {res.eigenvalue:.6g} (μ = {res.mode.multiplier:.4g}); from the "
               f"trajectories {res.eigenvalue_trajectories:.6g}")
    if len(names) == 2:
        fig, (ax, eax) = plt.subplots(1, 2, figsize=(12.8, 5.2))
        xs, ys = ph.coords[names[0]], ph.coords[names[1]]
        limit = float(np.quantile(np.abs(psi[finite]), COLOUR_QUANTILE)) if finite.any() \
            else 1.0
        img = ax.pcolormesh(xs, ys, psi.T, cmap="RdBu_r", shading="nearest", rasterized=True,
                            norm=AsinhNorm(linear_width=scale or 1.0, vmin=-(limit or 1.0),
                                          vmax=limit or 1.0))
        levels = _levels(psi)
        bar = fig.colorbar(img, ax=ax, label="isostable coordinate ψ (model units)",
                           ticks=levels)
        bar.ax.set_yticklabels([f"{v:.2g}" for v in levels], fontsize=7)
        _isochrons_and_cycle(ax, ph, isochrons, show_cycle, color="0.45", width=0.6,
                             legend=True)
        if finite.sum() > 3:
            ax.contour(xs, ys, psi.T, levels=levels, colors="black", linewidths=0.9,
                       linestyles="solid")
        _frame(ax, xs, ys, names)
        ok = np.isfinite(error) & (error > 0)
        low, high = (float(error[ok].min()), float(error[ok].max())) if ok.any() else \
            (1e-8, 1e-6)
        if high <= low:
            low, high = low / 2.0, high * 2.0
        img = eax.pcolormesh(xs, ys, np.where(ok, error, np.nan).T, cmap="viridis",
                             norm=LogNorm(low, high), shading="nearest", rasterized=True)
        fig.colorbar(img, ax=eax, label="estimated |error of ψ| (model units)")
        _isochrons_and_cycle(eax, ph, isochrons, show_cycle, color="white", width=0.5,
                             legend=False)
        _frame(eax, xs, ys, names)
        eax.set_title("estimated error of ψ", fontsize=10)
    else:
        fig, (ax, eax) = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True)
        xs = ph.coords[names[0]]
        ax.plot(xs, psi, ".", color="black", ms=1.5)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel("ψ (model units)")
        eax.semilogy(xs, error, ".", color="black", ms=1.5)
        eax.set_ylabel("estimated |error of ψ|")
        eax.set_xlabel(names[0])
    fixed = ", ".join(f"{k} = {v:g}" for k, v in ph.fixed.items())
    where = f" ({fixed})" if fixed else ""
    what = "isostables and isochrons" if len(names) == 2 else "isostable coordinate ψ"
    ax.set_title(title or f"{model.title}: {what}{where}\n{heading}", fontsize=10)
    fig.tight_layout()
    return fig
