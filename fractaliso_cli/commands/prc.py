"""`fractaliso prc`: the finite phase response curve and its box-counting dimension (Fig. 12),
or (``prc.kind = "infinitesimal"``) the infinitesimal PRC ∇Θ on the cycle by two methods."""

from __future__ import annotations

import math

from ..paper import paper
from ..results.rows import N_SIGMA, Row, band_around, settings_of
from .base import Command, _echo, figure, report_check


def requires(cfg):
    if cfg.prc is None:
        return ("field 'prc': the prc command needs a [prc] table with direction (and "
                "amplitude, points, optionally [prc.closeup]), or kind = \"infinitesimal\" "
                "(and points)")
    return None


def run(ctx, path):
    from ..experiments import prc

    return prc.run(ctx.cfg, checkpoint_for=path, config_dir=ctx.config_path.parent,
                   out=ctx.out, **ctx.run_options())


def _infinitesimal(res) -> bool:
    from ..analysis.iprc import IprcResult

    return isinstance(res, IprcResult)


def write(path, res, ctx):
    from ..io.prc import write_iprc, write_prc

    (write_iprc if _infinitesimal(res) else write_prc)(path, res, **ctx.provenance())


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.readback import read_prc

    return read_prc(path, resolve_model(ctx.cfg)[0])


def draw(res, ctx):
    from ..plots.prc import plot_iprc, plot_prc

    plot = plot_iprc if _infinitesimal(res) else plot_prc
    return figure(ctx, ".prc.png", plot(res, title=ctx.cfg.plot.title))


def show_infinitesimal(res) -> None:
    for w in res.warnings:
        _echo(f"warning: {w}", err=True)
    failed = int((res.gradient.status != 0).sum())
    _echo(f"infinitesimal PRC Z = grad Theta at {len(res.theta)} phases on the cycle "
          f"(omega0 = {res.problem.omega0:.10g}, {res.omega0_source}; cycle period "
          f"{res.cycle.period:.10g})")
    _echo(f"adjoint method: largest normalisation correction |omega0 / (Z . F) - 1| = "
          f"{res.adjoint.correction:.2e}")
    _echo(f"gradient of the Fourier average: {len(res.theta) - failed}/{len(res.theta)} "
          f"phases; max |Z_adjoint - Z_gradient| = {res.max_difference:.2e} over theta and "
          "components")
    fin = res.finite
    if fin is not None:
        errors = ", ".join(f"{e:.2e} at |e| = {a:g}" for a, e in zip(fin.amplitudes,
                                                                       fin.errors))
        _echo(f"finite PRC along {fin.label}: max |Z_e/|e| - Z . e| = {errors}; order of the "
              f"approach {fin.order:.3f} (1 expected)")


def show(res, ctx):
    if _infinitesimal(res):
        show_infinitesimal(res)
        return
    _echo(res.stats.summary, err=True)
    for w in res.warnings:
        _echo(f"warning: {w}", err=True)
    report_check(res.check)
    if res.problem.adaptive:
        import numpy as np

        _echo(f"adaptive horizon: {int(np.count_nonzero(res.converged == 1))}/"
              f"{len(res.converged)} phases settled to {res.problem.settle_tol:g} rad; "
              f"horizon used median {np.nanmedian(res.horizon_used):.6g}, max "
              f"{np.nanmax(res.horizon_used):.6g}")
    _echo(f"omega0 = {res.problem.omega0:.10g} ({res.omega0_source}); on-cycle check: "
          f"max |Theta(x(theta)) - theta| = {res.check_error:.2e} rad over "
          f"{len(res.check_theta)} points; Z relative to "
          f"{'theta' if res.reference_kind == 'theta' else 'the computed Theta(x(theta))'}")
    ref = (f"1 + beta = {1 + res.beta:.3f} (beta from {res.beta_source})"
           if res.beta is not None else "no beta to compare (set prc.beta or prc.psc_result)")
    from ..integrate.api import failures

    for curve, name in ((res.full, "full cycle"), (res.closeup, "close-up")):
        if curve is None:
            continue
        for k, a in enumerate(res.amplitudes):
            b = curve.box[k]
            dim = f"{b.dimension:.3f} +- {b.stderr:.3f}" if b is not None else "n/a"
            failed = failures(curve.status[k])
            _echo(f"{name} [{curve.window[0]:.4g}, {curve.window[1]:.4g}], |e| = {a:g}: "
                  f"{int(curve.status[k].size - (curve.status[k] != 0).sum())}/"
                  f"{curve.status[k].size} phases{f' ({failed})' if failed else ''}; "
                  f"box-counting dimension {dim}")
    _echo(ref)


def rows(job, result, attrs, section):
    """The box-counting dimension against 1 + β, β from the psc result this run read (the
    paper's 1 + β shown beside it)."""
    a = attrs
    if job.closed_form:
        from . import closed_form_rows

        return closed_form_rows.prc(job, result, attrs, section)
    if str(a.get("prc_kind", "finite")) == "infinitesimal":
        return []
    dim, se = float(a["box_dimension"][0]), float(a["box_dimension_stderr"][0])
    target = float(a["one_plus_beta"]) if "one_plus_beta" in a else None
    row = Row(job.id, section, "Fig. 12: box-counting dimension of the PRC graph, ML (E)", dim,
              stderr=se, paper=paper(job.paper), settings=settings_of(a))
    if target is not None and math.isfinite(target):
        row.band = band_around(target, job.tol, stderr=se)
        row.evidence = (f"1 + β = {target:.4g} with β from {a['beta_source']}, ± ({job.tol:g} "
                        f"+ {N_SIGMA:g} σ)")
    else:
        row.note = "no β to compare with (prc.beta or prc.psc_result)"
    return row and [row]


COMMAND = Command(
    order=90,
    figures=(".prc.png",), read=read,
    name="prc", suffix=".prc.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows,
    help="Finite phase response curve Z_e(theta) = Theta(x(theta) + e) - theta on the cycle "
         "(Fig. 12) and the box-counting dimension of its graph, or with prc.kind = "
         "\"infinitesimal\" Z(theta) = grad Theta on the cycle by the adjoint equation and by "
         "the gradient of the Fourier average; write <name>.prc.h5 and <name>.prc.png "
         "(checkpointed and resumable like phase).")
