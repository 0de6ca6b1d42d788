"""`fractaliso network`: reliability of impulse-driven neurons (Fig. 13, Appendix D)."""

from __future__ import annotations

import json

from .. import portable
from ..results.rows import Row
from .base import Command, _echo, report_check

# The network rows compare orders of magnitude: one draw of 100 neurons is noisy (over 5 draws
# the mean error of one model spans a factor 2 to 25).
NETWORK_DECADES = 1.0


def _config_json(ctx) -> str:
    from ..config import resolved_json

    return json.dumps({"members": [json.loads(resolved_json(c)) for c in ctx.cfg.members]},
                      sort_keys=True)


def run(ctx, path):
    from ..experiments import network

    return network.run(ctx.cfg, checkpoint_for=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.network import write_network

    write_network(path, res, config_text=ctx.text, config_json=_config_json(ctx),
                  profile=ctx.profile)


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..experiments.cycles import observable_of_config
    from ..io.readback import read_network

    models = [resolve_model(c)[0] for c in ctx.cfg.members]
    observables = [observable_of_config(c, m) for m, c in zip(models, ctx.cfg.members)]
    return read_network(path, models, observables, ctx.cfg.name, ctx.cfg.description)


def draw(res, ctx):
    from ..experiments import network
    from ..io.network import write_text
    from ..plots.figure import save
    from ..plots.network import plot_network

    md = write_text(ctx.out_path(".network.md"), network.markdown_tables(res))
    csv = write_text(ctx.out_path(".network.csv"), "\n".join(network.csv_rows(res)) + "\n")
    png = ctx.out_path(".network.png")
    save(plot_network(res, title=ctx.cfg.plot.title), png, dpi=ctx.cfg.plot.dpi)
    return [md, csv, png]


def show(res, ctx):
    from ..experiments import network

    _echo(res.stats.summary, err=True)
    for m in res.members:
        if m.check is not None:
            _echo(f"{m.label}: ", nl=False, err=not m.check.passed)
            report_check(m.check)
    failed = sum(m.n_failed for m in res.members)
    if failed:
        _echo(f"warning: {failed} neurons have no phase error (a trajectory escaped or "
              "failed); they are left out of the statistics", err=True)
    _echo(network.markdown_tables(res))


def rows(job, result, attrs, section):
    """log10 of the mean and maximum phase errors against Tables III-IV (within
    NETWORK_DECADES), and the Fig. 13(b) fractions (the paper draws bars and prints no
    number: info, with their binomial standard error)."""
    import numpy as np

    from ..io.hdf5 import read_datasets
    from ..paper import LABELS, NETWORK_MAX, NETWORK_MEAN, paper_row

    model_of = {v: k for k, v in LABELS.items()}
    labels = json.loads(attrs["labels"])
    d = read_datasets(result, "overall_mean", "overall_max", "overall_frac_above", "threshold",
                      "pulse_fraction")
    ours_mean, ours_max = d["overall_mean"][:, 0], d["overall_max"][:, 0]
    fractions, thresholds = d["overall_frac_above"][:, 0, :], d["threshold"]
    n = int(attrs["neurons"]) * len(d["pulse_fraction"])
    out = []
    for k, label in enumerate(labels):
        for j, thr in enumerate(thresholds):
            p = float(fractions[k, j])
            out.append(Row(f"{job.id}:frac{thr:.0e}:{label}", section,
                           f"Fig. 13(b): fraction of neurons with Δθ > {thr:.0e}, {label}", p,
                           stderr=float(np.sqrt(p * (1 - p) / n)) if n else None,
                           note=f"the paper gives this as a bar chart, not numbers; {n} "
                                "neuron-pulses"))
        for what, ours, table in (("mean", ours_mean, NETWORK_MEAN),
                                  ("max", ours_max, NETWORK_MAX)):
            theirs = paper_row(table, model_of.get(label, label), None)
            row = Row(f"{job.id}:{what}:{label}", section, f"log10 {what} phase error, {label}",
                      float(portable.log10(ours[k])) if ours[k] > 0 else None,
                      note=f"one draw of {attrs['neurons']} neurons")
            if theirs is not None and theirs > 0:
                row.paper = float(portable.log10(theirs))
                row.band = (row.paper - NETWORK_DECADES, row.paper + NETWORK_DECADES)
                row.evidence = (f"Appendix D, table_network_{what} ({theirs:.2e}), ± "
                                f"{NETWORK_DECADES:g} decade (NETWORK_DECADES: the spread of "
                                f"one draw of {attrs['neurons']} neurons)")
            out.append(row)
    return out


COMMAND = Command(
    order=100,
    resolved=_config_json,
    figures=(".network.md", ".network.csv", ".network.png"), read=read,
    name="network", suffix=".network.h5", loader="network", run=run, write=write, draw=draw,
    show=show, rows=rows,
    help="Network reliability under a common pulse with tiny noise (Fig. 13, Appendix D), for "
         "one model (a network table) or several (members tables); write <name>.network.h5, "
         ".md, .csv and .png.")
