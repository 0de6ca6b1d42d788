"""`fractaliso ftle`: the largest finite-time Lyapunov exponent on a grid (Figs. 4, 7)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ..results.rows import Row, settings_of
from .base import Command, CommandError, Option, _echo


def requires(cfg):
    if cfg.ftle is None or cfg.grid is None:
        return ("field 'ftle': the ftle command needs an [ftle] table (horizon, optional "
                "threshold) and a [grid]")
    return None


def run(ctx, path):
    from ..experiments import ftle

    return ftle.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.results import write_ftle

    write_ftle(path, res, **ctx.provenance())


def _phase_beside(ctx):
    """The phase result to draw beside the FTLE field: --compare, or the config's, looked for
    beside this result first (as --out moves both)."""
    from ..io.results import read_phase_grid

    compare = ctx.options.get("compare")
    if compare is not None:
        try:
            return read_phase_grid(compare)
        except (OSError, KeyError) as exc:
            raise CommandError(f"option --compare: cannot read the phase result {compare} "
                               f"({exc})", 2) from None
    if ctx.cfg.ftle.compare_phase:
        wanted = Path(ctx.cfg.ftle.compare_phase)
        found = next((p for p in (ctx.out / wanted.name, wanted) if p.exists()), None)
        if found is None:
            _echo(f"note: no phase result {wanted} to draw beside the FTLE field (run "
                  "`fractaliso phase` on the same config first)", err=True)
            return None
        return read_phase_grid(found)
    return None


def draw(res, ctx):
    from ..plots.figure import save
    from ..plots.ftle import plot_ftle

    phase = _phase_beside(ctx)
    orbit = None
    if res.model.kind == "map" and ctx.cfg.plot.show_cycle:
        from ..experiments.common import find_cycle, resolve_model

        model, params = resolve_model(ctx.cfg)
        orbit = find_cycle(ctx.cfg, model, params).points
    png = ctx.out_path(".ftle.png")
    save(plot_ftle(res, phase=phase, orbit=orbit), png, dpi=ctx.cfg.plot.dpi)
    return [png]


def show(res, ctx):
    import numpy as np

    _echo(res.stats.summary, err=True)
    finite = res.ftle[np.isfinite(res.ftle)]
    _echo(f"largest FTLE over T = {res.horizon:g}: min {finite.min():.4g}, median "
          f"{np.median(finite):.4g}, max {finite.max():.4g}")
    if res.threshold is not None:
        _echo(f"fraction above {res.threshold:g}: {np.mean(finite > res.threshold):.4f}")


def rows(job, result, attrs, section):
    import numpy as np

    from ..io.hdf5 import read_datasets

    ftle = read_datasets(result, "ftle")["ftle"]
    thr = float(attrs.get("threshold", math.nan))
    frac = float(np.nanmean(ftle > thr))
    return [Row(job.id, section, f"{job.caption.split(':')[0]}: share of the grid with FTLE "
                f"> {thr:g}", frac, settings=settings_of(attrs))]


COMMAND = Command(
    name="ftle", suffix=".ftle.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows,
    options=(Option("compare", Annotated[Path | None, typer.Option(
        "--compare", help="a phase result of the same grid to draw beside it")]),),
    help="Largest finite-time Lyapunov exponent on the config's grid; <name>.ftle.h5/.png.")
