"""`fractaliso place`: proposed sets A through the phaseless set of a coarse field (Sec. IV)."""

from __future__ import annotations

from .base import Command, _echo, figure


def write_placement(found, ctx, rank: int) -> list:
    """Write <name>.place.h5 and .place.png (also for psc and study with placed sets A); their
    paths."""
    return [_write_h5(found, ctx), *_draw(found, ctx, rank)]


def placement_folders(path, ctx) -> list:
    """Where a run with a placed set A keeps finished work: the checkpoint folders of its
    result and of <name>.place.h5."""
    from ..execution.checkpoint import checkpoint_folder

    return [checkpoint_folder(path), checkpoint_folder(ctx.out_path(".place.h5"))]


def _write_h5(found, ctx):
    """<name>.place.h5 (its field's checkpoint is among the kept folders of the run that placed
    A, dropped once that run's result is written)."""
    from ..io.study import write_placement as write_h5

    return write_h5(ctx.out_path(".place.h5"), found, **ctx.provenance())


def _draw(found, ctx, rank: int):
    from ..plots.study import plot_placement

    return figure(ctx, ".place.png", plot_placement(found, chosen=rank))


def requires(cfg):
    if cfg.psc is None or cfg.psc.placement is None:
        return ("field 'psc.placement': the place command needs a [psc.placement] table with "
                "a 2-D [psc.placement.grid] (axes, fixed)")
    return None


def run(ctx, path):
    from ..experiments import placement

    return placement.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, found, ctx):
    _write_h5(found, ctx)


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.readback import read_placement

    return read_placement(path, resolve_model(ctx.cfg)[0])


def draw(found, ctx):
    return _draw(found, ctx, ctx.cfg.psc.placement.rank)


def show(found, ctx):
    _echo(found.stats.summary, err=True)
    for k, p in enumerate(found.proposals, 1):
        _echo(f"{k}. {p.describe()}")


COMMAND = Command(
    order=40,
    figures=(".place.png",), read=read,
    name="place", suffix=".place.h5", requires=requires, run=run, write=write, draw=draw,
    show=show,
    help="Propose sets A for psc: compute the coarse phase field of the config's "
         "psc.placement table, find its high-phase-variation set and rank segments through "
         "it; write <name>.place.h5/.png.")
