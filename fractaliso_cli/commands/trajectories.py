"""`fractaliso trajectories`: a few trajectories and their asymptotic phases (Fig. 3)."""

from __future__ import annotations

from ..paper import FIG3_PHASES
from ..results.rows import Row, settings_of
from .base import Command, _echo


def requires(cfg):
    if cfg.trajectories is None:
        return ("field 'trajectories': the trajectories command needs a [trajectories] table "
                "(initial, t_end)")
    return None


def run(ctx, path):
    from ..experiments import trajectories

    return trajectories.run(ctx.cfg)


def write(path, res, ctx):
    from ..io.results import write_trajectories

    write_trajectories(path, res, **ctx.provenance())


def draw(res, ctx):
    from ..plots.figure import save
    from ..plots.ftle import plot_trajectories

    png = ctx.out_path(".traj.png")
    save(plot_trajectories(res, title=ctx.cfg.plot.title), png, dpi=ctx.cfg.plot.dpi)
    return [png]


def show(res, ctx):
    for label, th in zip(res.labels, res.phase):
        _echo(f"{label}: asymptotic phase {th:.6f} rad")


def rows(job, result, attrs, section):
    from ..io.hdf5 import read_datasets

    phase = read_datasets(result, "phase")["phase"]
    labels = str(attrs["labels"]).split(",")
    return [Row(f"{job.id}:{k}", section, f"Fig. 3 Θ, {label}", float(phase[k]),
                reference=FIG3_PHASES.get(label), target=FIG3_PHASES.get(label),
                tol_abs=2e-3, settings=settings_of(attrs),
                note="scipy DOP853 rtol 1e-11 reference")
            for k, label in enumerate(labels)]


COMMAND = Command(
    name="trajectories", suffix=".traj.h5", batch=False, requires=requires, run=run,
    write=write, draw=draw, show=show, rows=rows,
    help="Integrate the initial conditions of the config's trajectories table, store them "
         "and their asymptotic phases, and draw them (paper Fig. 3); <name>.traj.h5/.png.")
