"""`fractaliso trajectories`: a few trajectories and their asymptotic phases (Fig. 3)."""

from __future__ import annotations

from ..paper import REFERENCE
from ..results.rows import Row, settings_of
from .base import Command, _echo, figure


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


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.readback import read_trajectories

    model = resolve_model(ctx.cfg)[0]
    return read_trajectories(path, model, ctx.cfg.trajectories.variable or model.variables[0])


def draw(res, ctx):
    from ..plots.ftle import plot_trajectories

    return figure(ctx, ".traj.png", plot_trajectories(res, title=ctx.cfg.plot.title))


def show(res, ctx):
    for label, th in zip(res.labels, res.phase):
        _echo(f"{label}: asymptotic phase {th:.6f} rad")


# The reference phases of Fig. 3 (paper.REFERENCE, 6 decimals) within the accuracy of a
# Fourier average at T = 50 and rtol 1e-9.
PHASE_ATOL = 2e-3


def rows(job, result, attrs, section):
    from ..io.hdf5 import read_datasets
    from ..io.readback import trajectory_labels

    phase = read_datasets(result, "phase")["phase"]
    labels = trajectory_labels(str(attrs["labels"]))
    out = []
    for k, label in enumerate(labels):
        key = f"fig3:{label}"
        ref = REFERENCE[key] if key in REFERENCE else None
        row = Row(f"{job.id}:{k}", section, f"Fig. 3 Θ, {label}", float(phase[k]),
                  settings=settings_of(attrs))
        if ref is not None:
            row.reference = ref.value
            row.band = (ref.value - PHASE_ATOL, ref.value + PHASE_ATOL)
            row.evidence = f"reference {key} ± {PHASE_ATOL:g} ({ref.source})"
        out.append(row)
    return out


COMMAND = Command(
    order=80,
    figures=(".traj.png",), read=read,
    name="trajectories", suffix=".traj.h5", batch=False, requires=requires, run=run,
    write=write, draw=draw, show=show, rows=rows,
    help="Integrate the initial conditions of the config's trajectories table, store them "
         "and their asymptotic phases, and draw them (paper Fig. 3); <name>.traj.h5/.png.")
