"""`fractaliso place`: proposed sets A through the phaseless set of a coarse field (Sec. IV)."""

from __future__ import annotations

from .base import Command, _echo


def write_placement(found, ctx, rank: int):
    """Write <name>.place.h5 and .place.png (also for psc and study with placed sets A)."""
    from ..execution.checkpoint import remove_checkpoint
    from ..io.study import write_placement as write_h5
    from ..plots.figure import save
    from ..plots.study import plot_placement

    h5 = write_h5(ctx.out_path(".place.h5"), found, **ctx.provenance())
    remove_checkpoint(h5)
    save(plot_placement(found, chosen=rank), ctx.out_path(".place.png"), dpi=ctx.cfg.plot.dpi)
    return h5


def requires(cfg):
    if cfg.psc is None or cfg.psc.placement is None:
        return ("field 'psc.placement': the place command needs a [psc.placement] table with "
                "a 2-D [psc.placement.grid] (axes, fixed)")
    return None


def run(ctx, path):
    from ..experiments import placement

    return placement.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, found, ctx):
    write_placement(found, ctx, ctx.cfg.psc.placement.rank)


def draw(found, ctx):
    return [ctx.out_path(".place.png")]


def show(found, ctx):
    _echo(found.stats.summary, err=True)
    for k, p in enumerate(found.proposals, 1):
        _echo(f"{k}. {p.describe()}")


COMMAND = Command(
    name="place", suffix=".place.h5", requires=requires, run=run, write=write, draw=draw,
    show=show,
    help="Propose sets A for psc: compute the coarse phase field of the config's "
         "psc.placement table, find its high-phase-variation set and rank segments through "
         "it; write <name>.place.h5/.png.")
