"""`fractaliso phase`: Θ on a 1-D line or 2-D cross-section (Figs. 1, 2, 5, 6)."""

from __future__ import annotations

import math

from ..paper import FIG6_DELTA_STAR
from ..results.rows import Row, settings_of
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
    _echo(f"omega0 = {res.problem.omega0:.10g} ({res.omega0_source}); "
          f"{n - res.n_failed}/{n} phases, {res.n_failed} outside the basin or failed")


def rows(job, result, attrs, section):
    n, bad = int(attrs["n_total"]), int(attrs["n_failed"])
    out = [Row(job.id, section, f"{job.caption.split(':')[0]}: phases in the basin",
               float(n - bad), settings=settings_of(attrs), note=f"{n} initial conditions")]
    if job.id == "phase:fig6":
        out.append(_delta_star_row(job, result, attrs, section))
    return out


def _delta_star_row(job, result, attrs, section) -> Row:
    """Fig. 6: Δ*, the smallest complete self-similar pattern on the line."""
    from ..analysis.patterns import smallest_pattern
    from ..io.hdf5 import dataset_names, read_datasets

    axis = next(k for k in ("y", "x") if k in dataset_names(result))
    data = read_datasets(result, axis, "phase")
    delta, resolution, widths = smallest_pattern(data[axis], data["phase"])
    return Row(f"{job.id}:delta_star", section, "Fig. 6: Δ*, the smallest self-similar "
               "pattern on x = 2", delta if math.isfinite(delta) else None,
               paper=FIG6_DELTA_STAR, target=FIG6_DELTA_STAR, tol_rel=0.5,
               settings=settings_of(attrs),
               note=f"{len(widths)} complete patterns between the wraps of Θ through 0, "
                    f"widths {widths.min():.2g} to {widths.max():.2g}; resolution "
                    f"{resolution:.2g}; the paper: \"of the order of 3e-5\""
               if len(widths) else "fewer than two wraps of Θ through 0 on the line")


COMMAND = Command(
    figures=(".png",), read=read,
    name="phase", suffix=".h5", requires=requires, run=run, write=write, draw=draw, show=show,
    rows=rows,
    help="Compute the asymptotic phase on a grid; write <name>.h5 and <name>.png.\n\n"
         "Finished chunks are checkpointed beside the result: re-running the same command "
         "after an interruption computes only what is missing.")
