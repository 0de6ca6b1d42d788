"""Finite PRC figures like the paper's Fig. 12: Z_e(θ) over the cycle with the cycle's
direction variable beneath it (the quiescent segment shows as the flat stretch), a close-up,
and the box counts of the graph against 1 + β."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _scatter(ax, theta, z, amps, label):
    for k, a in enumerate(amps):
        ax.plot(theta, z[k], ",", ms=1, alpha=0.9 if len(amps) == 1 else 0.7,
                label=f"‖e‖ = {a:g}" if len(amps) > 1 else None, rasterized=True)
    ax.set_ylabel(r"$Z_e(\theta)$ [rad]")
    finite = np.asarray(z)[np.isfinite(z)]
    if finite.size:
        lo, hi = finite.min(), finite.max()
        pad = 0.06 * max(hi - lo, 1e-3)
        ax.set_ylim(max(lo - pad, -np.pi * 1.05), min(hi + pad, np.pi * 1.05))
    if len(amps) > 1:
        ax.legend(fontsize=7, markerscale=20, loc="upper right")


def _column_ticks(ax, columns, most: int = 6):
    """Label the log axis of box columns at (at most ``most``) counted columns only: over less
    than two decades matplotlib labels every minor tick too, and the labels run together."""
    from matplotlib.ticker import NullFormatter

    cols = np.unique(np.asarray(columns, dtype=float))
    if cols.size == 0:
        return
    if cols.size > most:
        cols = np.unique(cols[np.round(np.linspace(0, cols.size - 1, most)).astype(int)])
    ax.set_xticks(cols, [f"{c:g}" for c in cols])
    ax.xaxis.set_minor_formatter(NullFormatter())


def plot_prc(res, *, title: str | None = None):
    """Panels (a) Z_e over the cycle with the direction variable beneath it, (b) the close-up
    when there is one, (c) box counts N(m) of the graph with their fitted slopes and 1 + β."""
    full, close = res.full, res.closeup
    pb = res.problem
    amps = res.amplitudes
    ncols = 3 if close is not None else 2
    fig = plt.figure(figsize=(5.0 * ncols, 5.4))
    gs = fig.add_gridspec(2, ncols, height_ratios=[3.0, 1.0], hspace=0.08, wspace=0.28,
                          left=0.06, right=0.985, bottom=0.1, top=0.88)

    ax = fig.add_subplot(gs[0, 0])
    _scatter(ax, full.theta, full.z, amps, res.direction_label)
    ax.set_xlim(0, 2 * np.pi)
    ax.tick_params(labelbottom=False)
    box = full.box[0]
    dim = f"box dimension {box.dimension:.3f}" if box is not None else "box dimension —"
    ax.set_title(f"(a) finite PRC, ‖e‖ = {amps[0]:g} along {res.direction_label}; {dim}",
                 fontsize=9)
    if close is not None:
        ax.axvspan(*close.window, color="tab:orange", alpha=0.15, lw=0)
    ax2 = fig.add_subplot(gs[1, 0], sharex=ax)
    j = int(np.argmax(np.abs(res.direction)))
    ax2.plot(full.theta, full.states[:, j], color="0.3", lw=0.8)
    ax2.set_ylabel(f"{pb.model.variables[j]} on the cycle", fontsize=8)
    ax2.set_xlabel(r"$\theta$ [rad]")

    col = 1
    if close is not None:
        ax = fig.add_subplot(gs[0, 1])
        _scatter(ax, close.theta, close.z, amps, res.direction_label)
        ax.set_xlim(*close.window)
        ax.tick_params(labelbottom=False)
        cb = close.box[0]
        ax.set_title(f"(b) close-up θ ∈ [{close.window[0]:g}, {close.window[1]:g}]"
                     + (f"; box dimension {cb.dimension:.3f}" if cb is not None else ""),
                     fontsize=9)
        ax2 = fig.add_subplot(gs[1, 1], sharex=ax)
        ax2.plot(close.theta, close.states[:, j], color="0.3", lw=0.8)
        ax2.set_xlabel(r"$\theta$ [rad]")
        col = 2

    ax = fig.add_subplot(gs[:, col])
    for label, curve, marker in (("full cycle", full, "o"), ("close-up", close, "s")):
        if curve is None or curve.box[0] is None:
            continue
        b = curve.box[0]
        line, = ax.loglog(b.columns, b.counts, marker, ms=3.5, label=f"{label}: slope "
                          f"{b.dimension:.3f} ± {b.stderr:.3f}")
        lo, hi = b.fit
        c = b.columns[lo:hi + 1].astype(float)
        coef = np.polyfit(np.log(c), np.log(b.counts[lo:hi + 1]), 1)
        ax.loglog(c, np.exp(coef[1]) * c ** coef[0], "-", lw=0.8, color=line.get_color())
    if res.beta is not None and full.box[0] is not None:
        b = full.box[0]
        c = b.columns.astype(float)
        ax.loglog(c, b.counts[-1] * (c / c[-1]) ** (1 + res.beta), "--", color="0.4", lw=0.8,
                  label=f"slope 1 + β = {1 + res.beta:.2f} (β: "
                        f"{res.beta_source.split(';')[0]})")
    _column_ticks(ax, np.concatenate([c.box[0].columns for c in (full, close)
                                      if c is not None and c.box[0] is not None] or [[]]))
    ax.set_xlabel("box columns m (box side 1/m of each axis)")
    ax.set_ylabel("boxes N(m)")
    ax.set_title("(c) box counting of the PRC graph", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")

    fig.suptitle(title or f"{pb.model.title}: finite phase response curve "
                 f"({len(full.theta)} phases; ω0 {res.omega0_source}; on-cycle check "
                 f"max |Θ − θ| = {res.check_error:.1e})", fontsize=10)
    return fig


def plot_iprc(res, *, title: str | None = None):
    """The infinitesimal PRC: per state variable, Z_k(θ) by the adjoint equation (line) and by
    the gradient of the Fourier average (dots), the cycle variable beneath; then |a − b|; with
    a direction, the finite PRC's error max |Z_e/|e| − Z · ê| against |e| (log-log, slope 1
    beside it)."""
    pb = res.problem
    names = pb.model.variables
    n = len(names)
    rows = n + 1 + (res.finite is not None)
    fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.1 * rows + 0.6), squeeze=False)
    axes = axes[:, 0]
    for ax in axes[1:n + 1]:
        ax.sharex(axes[0])
    for ax in axes[:n]:
        ax.tick_params(labelbottom=False)
    th = res.theta
    step = max(1, len(th) // 200)
    for k, ax in enumerate(axes[:n]):
        ax.plot(th, res.adjoint.z[:, k], "-", lw=1.2, color="tab:blue", label="adjoint")
        ax.plot(th[::step], res.gradient.z[::step, k], ".", ms=3.5, color="tab:orange",
                label="gradient of the Fourier average")
        ax.set_ylabel(rf"$Z_{{{names[k]}}}(\theta)$", fontsize=9)
        twin = ax.twinx()
        twin.plot(th, res.states[:, k], color="0.6", lw=0.7)
        twin.set_ylabel(f"{names[k]} on the cycle", fontsize=7, color="0.45")
        twin.tick_params(labelsize=7, colors="0.45")
    axes[0].legend(fontsize=7, loc="best")
    diff = res.difference
    ax = axes[n]
    for k in range(n):
        d = np.where(diff[:, k] > 0, diff[:, k], np.nan)
        if np.any(np.isfinite(d)):
            ax.semilogy(th, d, lw=0.8, label=names[k])
    ax.set_ylabel("|adjoint − gradient|", fontsize=8)
    ax.set_xlabel(r"$\theta$ [rad]")
    ax.set_xlim(0, 2 * np.pi)
    if n > 1:
        ax.legend(fontsize=7, loc="upper right", ncol=n)
    if res.finite is not None:
        _finite_panel(axes[n + 1], res.finite)
    fig.suptitle(title or f"{pb.model.title or pb.model.name}: infinitesimal PRC ∇Θ "
                 f"({len(th)} phases; max |a − b| = {res.max_difference:.1e}; adjoint "
                 f"normalisation {res.adjoint.correction:.1e})", fontsize=9)
    fig.tight_layout()
    return fig


def _finite_panel(ax, fin) -> None:
    """max_θ |Z_e/|e| − Z · ê| against |e|, with the line of slope 1 through the smallest."""
    amps, errs = fin.amplitudes, fin.errors
    ok = np.isfinite(errs) & (errs > 0)
    ax.loglog(amps[ok], errs[ok], "o-", color="tab:blue", ms=4,
              label=f"finite PRC along {fin.label} (order {fin.order:.2f})")
    if ok.any():
        k = int(np.argmin(np.where(ok, amps, np.inf)))
        ax.loglog(amps, errs[k] * amps / amps[k], ":", color="0.5", label="slope 1")
    ax.set_xlabel("|e|")
    ax.set_ylabel(r"max$_\theta$ |Z$_e$/|e| − Z·ê|", fontsize=8)
    ax.legend(fontsize=7, loc="upper left")
