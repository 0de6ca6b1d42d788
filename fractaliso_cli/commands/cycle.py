"""`fractaliso cycle`: the attracting cycle or invariant circle (Table II)."""

from __future__ import annotations

import math

from ..results.rows import Row
from .base import Command, CommandError, _echo, figure


def run(ctx, path):
    from ..analysis.cycle import CycleNotFound
    from ..config import ConfigError
    from ..experiments.common import resolve_model
    from ..experiments.cycles import find_cycle
    from ..experiments.observable_check import check_observable

    model, params = resolve_model(ctx.cfg)
    check_observable(ctx.cfg, model, params)  # g places the cycle's phase marks
    try:
        return model, find_cycle(ctx.cfg, model, params, with_floquet=True)
    except ConfigError:
        raise
    except (CycleNotFound, ValueError) as exc:
        raise CommandError(f"no cycle found: {exc}", 1) from None


def write(path, res, ctx):
    from ..io.results import write_cycle

    model, cyc = res
    write_cycle(path, cyc, model=model, omega0_paper=model.omega0_paper, **ctx.provenance(),
                reference=None if ctx.cfg.model.parameters else model.reference)


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.readback import read_cycle

    return read_cycle(path, resolve_model(ctx.cfg)[0])


def draw(res, ctx):
    from ..plots.cycle import plot_cycle

    model, cyc = res
    return figure(ctx, ".cycle.png", plot_cycle(model, cyc, title=ctx.cfg.plot.title))


def show(res, ctx):
    model, cyc = res
    unit = "iterations" if model.kind == "map" else "time units"
    _echo(f"{model.title}: {'invariant circle' if model.kind == 'map' else 'limit cycle'}")
    _echo(f"  period T0        = {cyc.period:.12g} {unit}"
          + (f"  (rotation number nu0 = {1.0 / cyc.period:.12g})" if model.kind == "map"
             else ""))
    _echo(f"  omega0 computed  = {cyc.omega0:.12g}")
    given = "paper" if ctx.cfg.model.kind is None else "config"  # model.omega0 of a user model
    if math.isfinite(model.omega0_paper):
        _echo(f"  omega0 {given:<9} = {model.omega0_paper:.12g}   (relative difference "
              f"{(model.omega0_paper - cyc.omega0) / cyc.omega0:+.2e})")
    else:
        _echo("  omega0 config    = not given (a user model without omega0)")
    if model.reference is not None and not ctx.cfg.model.parameters:
        ref = model.reference
        _echo(f"  omega0 reference = {ref.omega0:.12g}   ({ref.source})")
    for name, (lo, hi) in zip(model.variables, cyc.ranges):
        _echo(f"  {name:>3} range on cycle: [{lo:.8g}, {hi:.8g}]  (length {hi - lo:.8g})")
    _echo(f"  point on cycle: ({', '.join(f'{v:.10g}' for v in cyc.point)})")
    if cyc.floquet is not None:
        fl = cyc.floquet
        if model.kind == "map":
            _echo(f"  multipliers per iteration (Lyapunov; {'stable' if fl.stable else 'UNSTABLE'}"
                  f" circle; the tangent one within {fl.trivial_error:.1e} of 1):")
        else:
            _echo(f"  Floquet multipliers ({'stable' if fl.stable else 'UNSTABLE'} cycle; "
                  f"trivial one within {fl.trivial_error:.1e} of 1):")
        for mu, lam in zip(fl.multipliers, fl.exponents):
            _echo(f"    mu = {_complex(mu)}   exponent {_complex(lam)}")


def _complex(z) -> str:
    z = complex(z)
    return f"{z.real:+.10g}" if z.imag == 0.0 else f"{z.real:+.10g} {z.imag:+.6g}i"


# The digits the reference values carry (paper.REFERENCE): ω0 to 10 significant digits, ν0 of
# the maps to 12; the cycle search reaches them (a relative tolerance of about 1e-12).
OMEGA0_RTOL = 5e-8
NU0_ATOL = 1e-10


def rows(job, result, attrs, section):
    from ..models import get_model
    from ..paper import REFERENCE

    if job.closed_form:
        from . import closed_form_rows

        return closed_form_rows.cycle(job, result, attrs, section)

    model = get_model(str(attrs["model"]))
    ref = model.reference.omega0 if model.reference else None
    if model.kind == "map":
        nu = 1.0 / float(attrs["period"])
        nu_paper = model.omega0_paper / (2 * math.pi)
        key = f"nu0:{model.name}"
        nu_ref = REFERENCE[key].value if key in REFERENCE else None
        row = Row(job.id, section, f"ν0 {model.title}", nu, paper=nu_paper, reference=nu_ref)
        if nu_ref is not None:
            row.band = (nu_ref - NU0_ATOL, nu_ref + NU0_ATOL)
            row.evidence = f"reference {key} ± {NU0_ATOL:g} ({REFERENCE[key].source})"
            if abs(nu_paper - nu_ref) > NU0_ATOL:
                row.note = (f"the paper's ν0 {nu_paper:.10g} is {nu_paper - nu_ref:+.1e} from "
                            "the reference")
        return [row]
    value = float(attrs["omega0"])
    row = Row(job.id, section, f"ω0 {model.title}", value, paper=model.omega0_paper,
              reference=ref)
    if ref is not None:
        row.band = (ref * (1 - OMEGA0_RTOL), ref * (1 + OMEGA0_RTOL))
        row.evidence = (f"reference omega0:{model.name} × (1 ± {OMEGA0_RTOL:g}) "
                        f"({model.reference.source})")
        off = (model.omega0_paper - ref) / ref
        if abs(off) > OMEGA0_RTOL:
            row.note = f"the paper's ω0 is {off:+.2e} (relative) from the reference"
    return [row]


COMMAND = Command(
    order=10,
    figures=(".cycle.png",), read=read, draw=draw,
    name="cycle", suffix=".cycle.h5", batch=False, run=run, write=write, show=show, rows=rows,
    help="Find the limit cycle (or invariant circle): T0, omega0, variable ranges, phase "
         "points; write <name>.cycle.h5 and <name>.cycle.png.")
