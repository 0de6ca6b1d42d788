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


PHASE_TICKS = ([0.0, math.pi / 2, math.pi, 3 * math.pi / 2, TWO_PI],
               ["0", "π/2", "π", "3π/2", "2π"])
CYCLE_STYLE = dict(color="black", lw=1.4, ls="--")
# A map's attractor is sampled in phase order; a step this many times the median step is a
# wrap of a periodic variable (y mod 1), where the drawn curve must break.
_WRAP_FACTOR = 20.0


def phase_colorbar(fig, img, ax):
    """The colour bar of Θ, ticked at 0, π/2, π, 3π/2, 2π."""
    cb = fig.colorbar(img, ax=ax, ticks=PHASE_TICKS[0])
    cb.ax.set_yticklabels(PHASE_TICKS[1])
    cb.set_label("asymptotic phase Θ")
    return cb


def _cycle_curve(pts: np.ndarray, wraps: bool) -> np.ndarray:
    """(k, 2) cycle points in phase order as one closed curve; with ``wraps`` (a map's
    attractor on a torus), NaN rows where a periodic variable wraps."""
    pts = np.vstack([pts, pts[:1]])
    steps = np.hypot(*np.diff(pts, axis=0).T)
    if not wraps or steps.size == 0:
        return pts
    cut = np.flatnonzero(steps > _WRAP_FACTOR * max(float(np.median(steps)), 1e-300))
    return np.insert(pts, cut + 1, np.nan, axis=0)


def _mark_closeups(ax, regions, xlim, ylim) -> None:
    """A black rectangle with a white halo per region (visible on any colour of the cyclic
    map), its label outside the corner nearest the middle of the axes."""
    from matplotlib import patheffects
    from matplotlib.patches import Rectangle

    halo = [patheffects.withStroke(linewidth=3.0, foreground="white")]
    cx, cy = np.mean(xlim), np.mean(ylim)
    for r in regions:
        (x0, x1), (y0, y1) = _get(r, "x"), _get(r, "y")
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="black",
                               lw=1.3, zorder=5, path_effects=halo))
        label = _get(r, "label", "")
        if label:
            right, up = abs(x1 - cx) < abs(x0 - cx), abs(y1 - cy) < abs(y0 - cy)
            ax.annotate(label, (x1 if right else x0, y1 if up else y0),
                        textcoords="offset points", xytext=(3 if right else -3, 3 if up else -3),
                        ha="left" if right else "right", va="bottom" if up else "top",
                        fontsize=9, fontweight="bold", zorder=6, path_effects=halo)


def _get(obj, key, default=None):
    return obj.get(key, default) if isinstance(obj, dict) else getattr(obj, key, default)


def plot_phase(res: PhaseResult, *, title: str | None = None, isochrons: int = 5,
               show_cycle: bool = True, cmap: str = "hsv", markers=(), closeups=(), ax=None):
    """Θ with a cyclic colormap, ``isochrons`` equally spaced level sets (black), the cycle or
    attractor Γ (dashed black, named in a legend) and a rectangle per region of ``closeups``
    (items with ``x`` = (low, high), ``y`` = (low, high) and an optional ``label``).  A result
    with a ``gradient`` gets |∇Θ| on a log colour scale in a second panel (beside a
    cross-section, below a line), unless ``ax`` is given."""
    model = res.problem.model
    names = list(res.coords)
    gradient = getattr(res, "gradient", None)
    fig, gax = None, None
    if ax is None and gradient is not None:
        fig, (ax, gax) = plt.subplots(1, 2, figsize=(12.8, 5.2)) if len(names) == 2 else \
            plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True)
    elif ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 5.2) if len(names) == 2 else (8.0, 3.6))
    else:
        fig = ax.figure
    fixed = ", ".join(f"{k} = {v:g}" for k, v in res.fixed.items())
    if len(names) == 2:
        xs, ys = res.coords[names[0]], res.coords[names[1]]
        img = ax.pcolormesh(xs, ys, res.phase.T, cmap=cmap, vmin=0.0, vmax=TWO_PI,
                            shading="nearest", rasterized=True)
        phase_colorbar(fig, img, ax)
        _isochrons_and_cycle(ax, res, isochrons, show_cycle, color="black", width=0.8,
                             legend=True)
        _mark_closeups(ax, closeups, (xs[0], xs[-1]), (ys[0], ys[-1]))
        _frame(ax, xs, ys, names)
    else:
        xs = res.coords[names[0]]
        ax.plot(xs, res.phase, ",", color="black") if len(xs) > 20_000 else \
            ax.plot(xs, res.phase, ".", color="black", ms=1.5)
        for m in markers:
            ax.axvline(m, color="red", ls="--", lw=0.8)
        if len(xs) > 1:
            ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(0, TWO_PI)
        ax.set_yticks([0, math.pi, TWO_PI], ["0", "π", "2π"])
        ax.set_xlabel(names[0])
        ax.set_ylabel("Θ")
    where = f" ({fixed})" if fixed else ""
    ax.set_title(title or f"{model.title}: asymptotic phase{where}", fontsize=10)
    if gax is not None:
        _gradient_panel(res, gax, isochrons, show_cycle)
        if len(names) != 2:
            ax.set_xlabel("")  # the shared axis is named below
    fig.tight_layout()
    return fig


def _isochrons_and_cycle(ax, res, isochrons: int, show_cycle: bool, *, color: str,
                         width: float, legend: bool) -> None:
    """Over a cross-section: ``isochrons`` equally spaced level sets of Θ and the cycle or
    attractor Γ (named in a legend with ``legend``)."""
    model = res.problem.model
    names = list(res.coords)
    xs, ys = res.coords[names[0]], res.coords[names[1]]
    for k in range(isochrons):
        ax.contour(xs, ys, _isochron_field(res.phase, TWO_PI * k / isochrons).T,
                   levels=[0.0], colors=color, linewidths=width)
    if show_cycle and res.cycle is not None:
        i, j = model.index(names[0]), model.index(names[1])
        curve = _cycle_curve(res.cycle.points[:, [i, j]], wraps=model.kind == "map")
        name = "attractor Γ" if model.kind == "map" else "limit cycle Γ"
        ax.plot(curve[:, 0], curve[:, 1], label=name if legend else None, **CYCLE_STYLE)
        if legend:
            ax.legend(loc="upper right", fontsize=8, framealpha=0.9)


def _frame(ax, xs, ys, names) -> None:
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])


def _gradient_panel(res, ax, isochrons: int, show_cycle: bool) -> None:
    """|∇Θ| (log colour scale) where the isochrons crowd, with the same isochrons and cycle."""
    from matplotlib.colors import LogNorm

    model = res.problem.model
    names = list(res.coords)
    mag = res.gradient_norm
    ok = np.isfinite(mag) & (mag > 0)
    mag = np.where(ok, mag, np.nan)
    low, high = (float(np.nanmin(mag)), float(np.nanmax(mag))) if ok.any() else (1.0, 10.0)
    if high <= low:
        low, high = low / 2.0, high * 2.0
    label = "|∇Θ| (rad per model unit)"
    if len(names) == 2:
        xs, ys = res.coords[names[0]], res.coords[names[1]]
        img = ax.pcolormesh(xs, ys, mag.T, cmap="viridis", norm=LogNorm(low, high),
                            shading="nearest", rasterized=True)
        ax.figure.colorbar(img, ax=ax, label=label)
        _isochrons_and_cycle(ax, res, isochrons, show_cycle, color="white", width=0.5,
                             legend=False)
        _frame(ax, xs, ys, names)
    else:
        xs = res.coords[names[0]]
        ax.plot(xs, mag, ".", color="black", ms=1.5)
        ax.set_yscale("log")
        ax.set_xlabel(names[0])
        ax.set_ylabel(label)
    if not ok.any():
        ax.text(0.5, 0.5, "no point has a gradient", transform=ax.transAxes, ha="center")
    ax.set_title(f"{model.title}: phase sensitivity |∇Θ|", fontsize=10)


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
