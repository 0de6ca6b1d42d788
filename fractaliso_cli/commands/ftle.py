"""`fractaliso ftle`: the largest finite-time Lyapunov exponent on a grid (Figs. 4, 7)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ..results.rows import Check, Row, settings_of
from .base import Command, CommandError, Option, _echo, figure


def requires(cfg):
    if cfg.ftle is None or cfg.grid is None:
        return ("field 'ftle': the ftle command needs an [ftle] table (horizon, optional "
                "threshold) and a [grid]")
    return None


def run(ctx, path):
    from dataclasses import replace

    from ..experiments import ftle

    if ctx.options.get("compare") is not None:
        _phase_beside(ctx)  # an unreadable --compare is refused before anything is computed
    res = ftle.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())
    if res.model.kind == "map" and ctx.cfg.plot.show_cycle:  # drawn over the field
        from ..experiments.common import resolve_model
        from ..experiments.cycles import find_cycle

        model, params = resolve_model(ctx.cfg)
        res = replace(res, cycle=find_cycle(ctx.cfg, model, params))
    return res


def write(path, res, ctx):
    from ..io.results import write_ftle

    write_ftle(path, res, **ctx.provenance())


def read(path, ctx):
    """An FTLE result file back as what :func:`draw` needs (nothing integrated)."""
    from ..experiments.common import resolve_model
    from ..io.readback import read_ftle

    return read_ftle(path, resolve_model(ctx.cfg)[0])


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
    from ..plots.ftle import plot_ftle

    phase = _phase_beside(ctx)
    orbit = res.cycle.points if res.cycle is not None and ctx.cfg.plot.show_cycle else None
    return figure(ctx, ".ftle.png", plot_ftle(res, phase=phase, orbit=orbit))


def show(res, ctx):
    import numpy as np

    _echo(res.stats.summary, err=True)
    finite = res.ftle[np.isfinite(res.ftle)]
    _echo(f"largest FTLE over T = {res.horizon:g}: min {finite.min():.4g}, median "
          f"{np.median(finite):.4g}, max {finite.max():.4g}")
    if res.threshold is not None:
        _echo(f"fraction above {res.threshold:g}: {np.mean(finite > res.threshold):.4f}")


def rows(job, result, attrs, section):
    """A figure row: the FTLE field drawn, finite on the grid; its share above the threshold
    (the paper draws it black and prints no number)."""
    import numpy as np

    from ..io.hdf5 import read_datasets

    ftle = np.asarray(read_datasets(result, "ftle")["ftle"], float)
    thr = float(attrs.get("threshold", math.nan))
    finite = np.isfinite(ftle)
    frac = float(np.mean(ftle[finite] > thr)) if finite.any() else None
    png = result.with_suffix(".png")
    checks = [Check("figure written", png.exists(), png.name),
              Check("FTLE finite on the whole grid", bool(finite.all()),
                    f"{int((~finite).sum())} of {ftle.size} not finite")]
    return [Row(job.id, section, f"{job.caption.split(':')[0]}: share of the grid with FTLE "
                f"> {thr:g}", frac, kind="figure", checks=checks, settings=settings_of(attrs))]


COMMAND = Command(
    order=70,
    figures=(".ftle.png",), read=read,
    name="ftle", suffix=".ftle.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows,
    options=(Option("compare", Annotated[Path | None, typer.Option(
        "--compare", help="a phase result of the same grid to draw beside it")]),),
    help="Largest finite-time Lyapunov exponent on the config's grid; <name>.ftle.h5/.png.")
