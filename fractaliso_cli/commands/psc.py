"""`fractaliso psc`: the phase sensitivity coefficient β = 1 − α on a set A (Figs. 8–11)."""

from __future__ import annotations

import math

from .. import portable
from ..paper import paper, source
from ..results.rows import N_SIGMA, Row, band_around, settings_of
from .base import Command, _echo, figure, report_check
from .place import placement_folders, write_placement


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


def keeps(path, ctx):
    """Where a psc run keeps finished work: its checkpoint, a placed set A's field and the
    rounds of a stratified run."""
    from ..experiments.psc import round_folders

    return [*placement_folders(path, ctx), *round_folders(path)]


def read(path, ctx):
    """A psc result file back as what :func:`draw` needs: its curves as stored, the fitted
    lines through them at the stored slopes (nothing integrated)."""
    import types

    import numpy as np

    from ..analysis.sensitivity import SensitivityResult, range_indices
    from ..experiments.common import resolve_model
    from ..experiments.psc import fit_settings
    from ..io.hdf5 import read_attrs, read_datasets

    a = read_attrs(path)
    d = read_datasets(path, "epsilon", "mean_f", "delta_theta", "frac_above", "f",
                      "epsilon_mid", "infinitesimal_coefficient")
    eps, ps = d["epsilon"], ctx.cfg.psc
    fit = _stored_fit(eps, d["mean_f"], float(a["alpha"]), float(a["alpha_stderr"]),
                      range_indices(eps, [float(v) for v in a["fit_range"]]))
    fixed, region = fit_settings(ps.fit_range, ps.fit_tolerance)
    fits_m = [_stored_fit(eps, frac, float(slope), float(se),
                          (fit.lo, fit.hi) if fixed is not None else region)
              for frac, slope, se in zip(d["frac_above"], np.atleast_1d(a["alpha_mdelta"]),
                                         np.atleast_1d(a["alpha_mdelta_stderr"]))]
    f = d["f"][np.any(np.isfinite(d["f"]), axis=1)]
    sens = SensitivityResult(eps, f, d["mean_f"], d["delta_theta"], d["frac_above"], fit,
                             float(a.get("noise_floor", 0.0)), fits_m,
                             d["infinitesimal_coefficient"], d["epsilon_mid"],
                             int(a["n_valid"]), int(a["n_total"]),
                             resolvable=float(a.get("epsilon_resolvable", 0.0)))
    problem = types.SimpleNamespace(model=resolve_model(ctx.cfg)[0])
    return types.SimpleNamespace(problem=problem, sensitivity=sens,
                                 reference_beta=float(a["beta_paper"]) if "beta_paper" in a
                                 else None)


def _stored_fit(eps, values, slope, stderr, where):
    """The fit of ``values`` over ``where`` ((lo, hi) indices, or the region that chooses
    them) with the stored ``slope`` and ``stderr``, its line through the centroid of the
    fitted points."""
    import numpy as np

    from ..analysis.sensitivity import fit_power_law

    if isinstance(where, tuple):
        fm = fit_power_law(eps, values, lo=int(where[0]), hi=int(where[1]))
    else:
        fm = fit_power_law(eps, values, region=where)
    x = portable.log(eps[fm.lo:fm.hi + 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        y = portable.log(values[fm.lo:fm.hi + 1])
    ok = np.isfinite(y)
    if ok.any() and np.isfinite(slope):
        fm.intercept = float(np.mean(y[ok]) - slope * np.mean(x[ok]))
    fm.slope, fm.stderr = slope, stderr
    return fm


def draw(res, ctx):
    from ..plots.psc import plot_psc

    return figure(ctx, ".psc.png", plot_psc(res))


def extras(res, ctx):
    """The placement of an automatically placed set A: <name>.place.h5 and .place.png."""
    if res.placement is None:
        return []
    return write_placement(res.placement, ctx, ctx.cfg.psc.placement.rank)


def show(res, ctx):
    from ..experiments.psc import slope_summary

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
    for line in slope_summary(s):
        _echo(line)
    _echo(f"{s.n_valid}/{s.n_total} sample points in the basin")
    if s.tails is not None:
        _echo(f"alpha error from 4 interleaved subsets of A: "
              f"{s.tails.alpha_subset_stderr:.4f} (bootstrap: {s.fit.stderr:.4f})")
    if res.placement is not None:
        placed = res.placement.proposals[cfg.psc.placement.rank - 1]
        _echo(f"set A placed automatically: {placed.describe()}")
    for w in s.fit.warnings + (s.tails.warnings if s.tails else []):
        _echo(f"warning: {w}; the estimate may not be trustworthy", err=True)


# The second estimator rests on the points it counts (f > δθ) over its fit range: below this
# many, its slope is a ratio of a few integers and the row is n/a, with the count shown.
MIN_COUNTED = 50


def _paper_row(row_id, section, quantity, value, stderr, key, tol, settings) -> Row:
    """A row compared with the paper's ``key`` within ``tol`` + N_SIGMA standard errors."""
    target = paper(key)
    return Row(row_id, section, quantity, value, stderr=stderr, paper=target,
               band=band_around(target, tol, stderr=stderr), settings=settings,
               evidence=f"the paper's {key} ({source(key)}) ± ({tol:g} + {N_SIGMA:g} σ)")


def counted_points(result, attrs) -> int:
    """Points with f > δθ (the first δθ) summed over the ε of the second estimator's fit."""
    import json

    import numpy as np

    from ..analysis.sensitivity import fit_power_law, range_indices
    from ..experiments.psc import fit_settings
    from ..io.hdf5 import read_datasets

    d = read_datasets(result, "epsilon", "frac_above")
    eps, frac = np.asarray(d["epsilon"], float), np.asarray(d["frac_above"][0], float)
    counts = np.rint(np.nan_to_num(frac) * int(attrs["n_valid"])).astype(int)
    cfg = json.loads(attrs["config_resolved"]).get("psc", {})
    fixed, region = fit_settings(cfg.get("fit_range", "auto"), cfg.get("fit_tolerance", 0.15))
    if fixed is None:
        fm = fit_power_law(eps, frac, region=region)
        lo, hi = fm.lo, fm.hi
    else:
        lo, hi = range_indices(eps, fixed)
    return int(counts[lo:hi + 1].sum())


def rows(job, result, attrs, section):
    a = attrs
    beta, se = float(a["beta"]), float(a["alpha_stderr"])
    label = job.caption.split(": ", 1)[-1] if job.caption else job.id
    if job.profile:
        label = f"{label} (paper settings)"
    warn = str(a.get("fit_warnings", ""))
    main = _paper_row(job.id, section, f"β {label}", beta, se, job.paper, job.tol,
                      settings_of(a))
    main.note = warn
    out = [main]
    alpha2 = float(a["alpha_mdelta"][0])
    se2 = float(a["alpha_mdelta_stderr"][0])
    se2 = se2 if math.isfinite(se2) else None
    delta = float(a["delta_theta"][0])
    n = counted_points(result, a)
    enough = math.isfinite(alpha2) and n >= MIN_COUNTED
    se2 = se2 if enough else None
    why = "" if enough else (
        f"undefined: no sample point has a phase jump above {delta:g} rad at the fitted "
        "epsilon" if n == 0 else
        f"n/a: rests on {n} counted points (f > {delta:g}) over its fit range, fewer than "
        f"{MIN_COUNTED}")
    if job.id == "psc:lorenz":  # the paper's α pair and D
        s = settings_of(a)
        out += [
            _paper_row("psc:lorenz:alpha1", section, "α Lorenz, first estimator", 1 - beta, se,
                       "alpha1:lorenz", job.tol, s),
            _paper_row("psc:lorenz:alpha2", section, f"α Lorenz, second estimator (δθ = "
                       f"{delta:g})", alpha2 if enough else None, se2, "alpha2:lorenz",
                       job.tol, s),
            _paper_row("psc:lorenz:D", section, "D Lorenz = N − α", 3 - (1 - beta), se,
                       "D:lorenz", job.tol, s),
        ]
        out[2].optional, out[2].count, out[2].note = True, n, why or f"{n} counted points"
    else:
        out.append(Row(f"{job.id}:beta2", section, f"β {label}, second estimator "
                       f"(1 − N + D, δθ = {delta:g})", 1 - alpha2 if enough else None,
                       stderr=se2, settings=settings_of(a), optional=True, count=n,
                       note=why or f"{n} counted points; the paper prints this estimator "
                       "only for Lorenz"))
    return out


def estimate(ctx):
    from ..experiments.estimate import psc_cost

    return psc_cost(ctx.cfg, ctx.workers)


COMMAND = Command(
    order=30,
    figures=(".psc.png",), read=read,
    name="psc", suffix=".psc.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows, estimate=estimate, keeps=keeps, extras=extras,
    help="Phase sensitivity coefficient beta = 1 - alpha on the set A of the config's psc "
         "table; write <name>.psc.h5 and <name>.psc.png (checkpointed and resumable like "
         "phase).")
