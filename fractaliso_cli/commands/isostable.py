"""`fractaliso isostable`: the slowest isostable coordinate ψ on a grid, with Θ beside it."""

from __future__ import annotations

from .base import Command, _echo, figure, report_check


def requires(cfg):
    if cfg.grid is None:
        return ("field 'grid': the isostable command needs a [grid] table with "
                "[grid.axes.<variable>] entries (and optionally an [isostable] table: points, "
                "time)")
    return None


def run(ctx, path):
    from ..experiments import isostable

    return isostable.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.isostable import write_isostable

    write_isostable(path, res, **ctx.provenance())


def keeps(path, ctx):
    """Where an isostable run keeps finished work: the phases', ψ's and the gradient's
    checkpoints."""
    from ..execution.checkpoint import checkpoint_folder
    from ..experiments.isostable import psi_path
    from ..experiments.phase import gradient_path

    return [checkpoint_folder(p) for p in (path, psi_path(path), gradient_path(path))]


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.isostable import read_isostable

    return read_isostable(path, resolve_model(ctx.cfg)[0])


def draw(res, ctx):
    from ..plots.isostable import plot_isostable

    pl = ctx.cfg.plot
    return figure(ctx, ".isostable.png", plot_isostable(
        res, title=pl.title, isochrons=pl.isochrons, show_cycle=pl.show_cycle))


def show(res, ctx):
    import numpy as np

    from ..integrate.api import failures

    ph = res.phase
    _echo(ph.summary, err=True)
    report_check(ph.check)
    for w in res.warnings:
        _echo(f"warning: {w}", err=True)
    m = res.mode
    circle = ph.problem.model.kind == "map"
    what = ("the circle's normal multiplier mu = {:.10g} per iteration: eigenvalue lambda = "
            "log(mu)" if circle else "slowest Floquet multiplier mu = {:.10g}: eigenvalue "
            "lambda = log(mu)/T0").format(m.multiplier)
    _echo(f"{what} = {res.eigenvalue:.10g}; from the trajectories "
          f"{res.eigenvalue_trajectories:.10g} (median over {res.eigenvalue_points} points, "
          f"relative difference {res.eigenvalue_difference:.1e})")
    ok = np.isfinite(res.psi)
    n = res.psi.size
    lad = res.ladder
    line = (f"psi extrapolated from |P| <= {lad.distance:.3g} over {lad.step:.6g} (ratio "
            f"{lad.ratio:.4g}): {int(ok.sum())}/{n} points")
    if ok.any():
        rel = res.psi_error[ok] / np.maximum(np.abs(res.psi[ok]), np.finfo(float).tiny)
        line += (f", from {np.min(res.psi[ok]):.6g} to {np.max(res.psi[ok]):.6g}, taken at t "
                 f"= {np.min(res.psi_time[ok]):.6g} to {np.max(res.psi_time[ok]):.6g}; "
                 f"estimated relative error at most {np.max(rel):.1e} (median "
                 f"{np.median(rel):.1e})")
    failed = failures(res.status)
    _echo(line + (f"; {failed}" if failed else ""))
    if circle:
        _echo(f"w(theta) on {len(res.theta)} circle points: its normal exponent within "
              f"{res.closure:.1e} of the circle's (relative); the circle's Fourier series fits "
              f"its orbit to {res.interpolation_error:.1e} (relative)")
    else:
        _echo(f"w(theta) on {len(res.theta)} cycle points: closure after one period "
              f"{res.closure:.1e}, cycle interpolation {res.interpolation_error:.1e} "
              "(relative)")


def estimate(ctx):
    from ..experiments.estimate import isostable_cost

    return isostable_cost(ctx.cfg, ctx.workers)


def rows(job, result, attrs, section):
    """Rows only where a closed form is known (the eigenvalue and ψ against it)."""
    if not job.closed_form:
        return []
    from . import closed_form_rows

    return closed_form_rows.isostable(job, result, attrs, section)


COMMAND = Command(
    order=95,
    figures=(".isostable.png",), read=read, keeps=keeps, estimate=estimate,
    name="isostable", suffix=".isostable.h5", requires=requires, run=run, write=write,
    draw=draw, show=show, rows=rows,
    help="The slowest isostable coordinate psi(x) of a stable limit cycle (an ODE) or "
         "invariant circle (a two-dimensional map) on a grid: "
         "the Koopman eigenfunction of the slowest Floquet exponent, psi = lim e^(-lambda t) "
         "w . (x(t) - gamma), its eigenvalue checked against the trajectories; Theta beside "
         "it; write <name>.isostable.h5 and <name>.isostable.png (checkpointed and resumable "
         "like phase).")
