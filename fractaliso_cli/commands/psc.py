"""`fractaliso psc`: the phase sensitivity coefficient β = 1 − α on a set A (Figs. 8–11)."""

from __future__ import annotations

import math

from ..paper import LORENZ_ALPHA, LORENZ_D
from ..results.rows import Row, settings_of
from .base import Command, _echo, report_check
from .place import write_placement


def requires(cfg):
    if cfg.psc is None:
        return ("field 'psc': the psc command needs a [psc] table with [psc.segment] "
                "(variable, start, stop, num, fixed) and direction")
    if cfg.psc.segment is None:
        return ("field 'psc.segment': the psc command needs one set A; this config gives its "
                "sets A in [study]: run `fractaliso study` on it")
    return None


def run(ctx, path):
    from ..experiments import psc

    return psc.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.results import write_psc

    write_psc(path, res, **ctx.provenance())


def draw(res, ctx):
    from ..plots.figure import save
    from ..plots.psc import plot_psc

    png = ctx.out_path(".psc.png")
    save(plot_psc(res), png, dpi=ctx.cfg.plot.dpi)
    return [png]


def show(res, ctx):
    cfg = ctx.cfg
    s = res.sensitivity
    _echo(res.stats.summary, err=True)
    report_check(res.check)
    ref = f"   (paper: {res.reference_beta:.2f})" if res.reference_beta is not None else ""
    _echo(f"beta = {s.beta:.4f} +- {s.fit.stderr:.4f}{ref}")
    _echo(f"alpha = {s.alpha:.5f} (first estimator, fit over epsilon in "
          f"[{s.fit.eps_range[0]:.2e}, {s.fit.eps_range[1]:.2e}], {s.fit.decades:.1f} "
          f"decades)")
    for d, fm in zip(s.delta_theta, s.fits_mdelta):
        _echo(f"alpha = {fm.slope:.5f} +- {fm.stderr:.4f} (second estimator, "
              f"delta_theta = {d:g})")
    _echo(f"{s.n_valid}/{s.n_total} sample points in the basin")
    if s.tails is not None:
        _echo(f"alpha error from 4 interleaved subsets of A: "
              f"{s.tails.alpha_subset_stderr:.4f} (bootstrap: {s.fit.stderr:.4f})")
    if res.placement is not None:
        placed = res.placement.proposals[cfg.psc.placement.rank - 1]
        _echo(f"set A placed automatically: {placed.describe()}")
        write_placement(res.placement, ctx, cfg.psc.placement.rank)
    for w in s.fit.warnings + (s.tails.warnings if s.tails else []):
        _echo(f"warning: {w}; the estimate may not be trustworthy", err=True)


def rows(job, result, attrs, section):
    a = attrs
    beta, se = float(a["beta"]), float(a["alpha_stderr"])
    label = job.caption.split(": ", 1)[-1] if job.caption else job.id
    if job.profile:
        label = f"{label} (paper settings)"
    out = [Row(job.id, section, f"β {label}", beta, stderr=se, paper=job.beta_paper,
               target=job.beta_paper, tol_abs=job.beta_tol, settings=settings_of(a),
               explained=bool(job.explained), note=job.explained
               or str(a.get("fit_warnings", "")))]
    alpha2 = float(a["alpha_mdelta"][0])
    se2 = float(a["alpha_mdelta_stderr"][0])
    if job.id == "psc:lorenz":  # the paper's α pair and D
        out += [
            Row("psc:lorenz:alpha1", section, "α Lorenz, first estimator", 1 - beta, stderr=se,
                paper=LORENZ_ALPHA[0], target=LORENZ_ALPHA[0], tol_abs=0.05,
                settings=settings_of(a)),
            Row("psc:lorenz:alpha2", section, "α Lorenz, second estimator (δθ = 0.5)", alpha2,
                stderr=se2, paper=LORENZ_ALPHA[1], target=LORENZ_ALPHA[1], tol_abs=0.05,
                settings=settings_of(a)),
            Row("psc:lorenz:D", section, "D Lorenz = N − α", 3 - (1 - beta), stderr=se,
                paper=LORENZ_D, target=LORENZ_D, tol_abs=0.05, settings=settings_of(a)),
        ]
    else:
        delta = float(a["delta_theta"][0])
        out.append(Row(f"{job.id}:beta2", section, f"β {label}, second estimator "
                       f"(1 − N + D, δθ = {delta:g})",
                       1 - alpha2 if math.isfinite(alpha2) else None,
                       stderr=se2 if math.isfinite(se2) else None, settings=settings_of(a),
                       optional=True,
                       note="" if math.isfinite(alpha2) else
                       f"undefined: no sample point has a phase jump above {delta:g} rad"
                       " at the fitted epsilon"))
    return out


COMMAND = Command(
    name="psc", suffix=".psc.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows,
    help="Phase sensitivity coefficient beta = 1 - alpha on the set A of the config's psc "
         "table; write <name>.psc.h5 and <name>.psc.png (checkpointed and resumable like "
         "phase).")
