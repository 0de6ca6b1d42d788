"""`fractaliso phase`: Θ on a 1-D line or 2-D cross-section (Figs. 1, 2, 5, 6)."""

from __future__ import annotations

import math

from ..paper import paper, source
from ..results.rows import Check, Row, band_around, settings_of
from .base import Command, _echo, report_check


def requires(cfg):
    if cfg.grid is None:
        return ("field 'grid': the phase command needs a [grid] table with "
                "[grid.axes.<variable>] entries")
    return None


def run(ctx, path):
    from ..experiments import phase

    return phase.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.results import write_phase

    write_phase(path, res, **ctx.provenance())


def keeps(path, ctx):
    """Where a phase run keeps finished work: the phases' checkpoint and the gradient's."""
    from ..execution.checkpoint import checkpoint_folder
    from ..experiments.phase import gradient_path

    return [checkpoint_folder(path), checkpoint_folder(gradient_path(path))]


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.results import read_phase

    return read_phase(path, resolve_model(ctx.cfg)[0])


def draw(res, ctx):
    from ..plots.figure import save
    from ..plots.phase import plot_horizon_map, plot_phase

    pl = ctx.cfg.plot
    png = ctx.out_path(".png")
    save(plot_phase(res, title=pl.title, isochrons=pl.isochrons, show_cycle=pl.show_cycle,
                    cmap=pl.cmap, markers=pl.markers, closeups=pl.closeups), png, dpi=pl.dpi)
    if res.problem.adaptive:
        save(plot_horizon_map(res), ctx.out_path(".horizon.png"), dpi=pl.dpi)
    return [png]


def show(res, ctx):
    n = res.phase.size
    _echo(res.summary, err=True)
    report_check(res.check)
    if res.problem.adaptive:
        import numpy as np

        settled = int(np.count_nonzero(res.converged == 1))
        _echo(f"adaptive horizon: {settled}/{n} phases settled to "
              f"{res.problem.settle_tol:g} rad; horizon used median "
              f"{np.nanmedian(res.horizon):.6g}, max {np.nanmax(res.horizon):.6g} "
              f"(map: {ctx.name}.horizon.png)")
    from ..integrate.api import failures

    failed = failures(res.status)
    _echo(f"omega0 = {res.problem.omega0:.10g} ({res.omega0_source}); "
          f"{n - res.n_failed}/{n} phases" + (f": {failed}" if failed else ""))
    if res.gradient is not None:
        _echo(gradient_line(res))


def gradient_line(res) -> str:
    """The summary's line about ∇Θ: the range of |∇Θ| and the points where it failed."""
    import numpy as np

    from ..integrate.api import failures

    norm = res.gradient_norm
    ok = np.isfinite(norm)
    n = norm.size
    line = f"phase gradient: {int(ok.sum())}/{n} points"
    if ok.any():
        line += (f", |grad Theta| from {norm[ok].min():.6g} to {norm[ok].max():.6g} "
                 f"(median {np.median(norm[ok]):.6g}) rad per model unit")
    failed = failures(res.gradient_status)
    if failed:
        line += f"; {failed}"
    return line + f" ({res.gradient_seconds:.3g} s)"


def figure_checks(result, png, min_share: float) -> tuple[float, list[Check]]:
    """The share of the grid with a phase and the checks of a phase figure: written, at least
    ``min_share`` valid, and no NaN phase where the status says the integration succeeded."""
    import numpy as np

    from ..io.hdf5 import read_datasets

    d = read_datasets(result, "phase", "status")
    phase, status = np.asarray(d["phase"], float), np.asarray(d["status"])
    share = float(np.isfinite(phase).mean())
    unexplained = int((np.isnan(phase) & (status == 0)).sum())
    return share, [
        Check("figure written", png.exists(), png.name),
        Check(f"share of valid points >= {min_share:g}", share >= min_share,
              f"{np.isfinite(phase).sum()} of {phase.size}"),
        Check("no NaN phase with a successful status", unexplained == 0,
              f"{unexplained} unexplained NaN"),
    ]


# A phase portrait must give a phase to this share of its grid (points outside the basin or
# failed are drawn white).
MIN_VALID_SHARE = 0.95


def rows(job, result, attrs, section):
    share, checks = figure_checks(result, result.with_suffix(".png"), MIN_VALID_SHARE)
    out = [Row(job.id, section, f"{job.caption.split(':')[0]}: share of the grid with a phase",
               share, kind="figure", checks=checks, settings=settings_of(attrs),
               note=f"{int(attrs['n_total'])} initial conditions")]
    if job.id == "phase:fig6":
        out.append(_delta_star_row(job, result, attrs, section))
    return out


# Δ*: the paper says "of the order of" its value: within a factor 1.5 either way.
DELTA_STAR_RTOL = 0.5


def _delta_star_row(job, result, attrs, section) -> Row:
    """Fig. 6: Δ*, the smallest complete self-similar pattern on the line."""
    from ..analysis.patterns import smallest_pattern
    from ..io.hdf5 import dims_of, read_datasets

    axis = dims_of(result, "phase")[0]
    data = read_datasets(result, axis, "phase")
    delta, resolution, widths = smallest_pattern(data[axis], data["phase"])
    key = job.paper
    target = paper(key)
    return Row(f"{job.id}:delta_star", section, "Fig. 6: Δ*, the smallest self-similar "
               "pattern on x = 2", delta if math.isfinite(delta) else None,
               paper=target, band=band_around(target, tol_rel=DELTA_STAR_RTOL),
               evidence=f"the paper's {key} ({source(key)}) × (1 ± {DELTA_STAR_RTOL:g})",
               settings=settings_of(attrs),
               note=f"{len(widths)} complete patterns between the wraps of Θ through 0, "
                    f"widths {widths.min():.2g} to {widths.max():.2g}; resolution "
                    f"{resolution:.2g}"
               if len(widths) else "fewer than two wraps of Θ through 0 on the line")


def estimate(ctx):
    from ..experiments.estimate import phase_cost

    return phase_cost(ctx.cfg, ctx.workers)


COMMAND = Command(
    order=20,
    figures=(".png",), read=read,
    name="phase", suffix=".h5", requires=requires, run=run, write=write, draw=draw, show=show,
    rows=rows, estimate=estimate, keeps=keeps,
    help="Compute the asymptotic phase on a grid; write <name>.h5 and <name>.png.\n\n"
         "Finished chunks are checkpointed beside the result: re-running the same command "
         "after an interruption computes only what is missing.")
