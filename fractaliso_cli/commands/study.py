"""`fractaliso study`: β at several settings with a verdict (Sec. IV and V)."""

from __future__ import annotations

import json

from ..results.rows import N_SIGMA, Row, band_around, settings_of
from .base import Command, _echo, figure
from .place import write_placement


def requires(cfg):
    if cfg.study is None:
        return ("field 'study': the study command needs a [study] table with kind = "
                "\"horizon\", \"rtol\", \"sample_size\" or \"segments\"")
    return None


def run(ctx, path):
    from ..experiments import study

    return study.run(ctx.cfg, result_path=path, out=ctx.out, config_dir=ctx.config_path.parent,
                     notify=lambda text: _echo(text, err=True), **ctx.run_options())


def write(path, res, ctx):
    from ..io.study import write_study

    write_study(path, res, **ctx.provenance())


def read(path, ctx):
    from ..experiments.common import resolve_model
    from ..io.readback import read_study

    return read_study(path, resolve_model(ctx.cfg)[0])


def draw(res, ctx):
    from ..plots.study import plot_study

    return figure(ctx, ".study.png", plot_study(res))


def extras(res, ctx):
    """The placement of automatically placed sets A: <name>.place.h5 and .place.png."""
    if res.placement is None:
        return []
    return write_placement(res.placement, ctx,
                           1 if res.kind == "segments" else ctx.cfg.psc.placement.rank)


def keeps(path, ctx):
    """A study keeps its chunks inside its level store (and a placed set A's field beside
    <name>.place.h5)."""
    from ..execution.checkpoint import LevelStore, checkpoint_folder

    return [LevelStore.root(path), checkpoint_folder(ctx.out_path(".place.h5"))]


def lasting(path, ctx):
    """The level store outlives the result: later studies reuse its levels."""
    from ..execution.checkpoint import LevelStore

    return [LevelStore.root(path)]


def _cost(level) -> str:
    """A level's wall time as shown: when computed, or that nothing was integrated."""
    if level.how.startswith("reused from"):
        return "nothing integrated"
    if level.how == "reused":
        return f"{level.wall_s:.1f} s when computed" if level.wall_s else "cost not recorded"
    return f"{level.wall_s:.1f} s"


def show(res, ctx):
    cfg = ctx.cfg
    ref = f"   (paper: beta = {res.reference_beta:.2f})" if res.reference_beta is not None else ""
    _echo(f"{cfg.name}: {res.kind} study{ref}")
    for lv in res.levels:
        sens = lv.sensitivity
        sub = sens.tails.alpha_subset_stderr if sens.tails else float("nan")
        cost = _cost(lv)
        _echo(f"  {lv.label:<18} beta = {sens.beta:.4f} +- {sens.fit.stderr:.4f} "
              f"(subsets {sub:.4f})  n_valid {sens.n_valid}  [{lv.how}, {cost}]")
        for w in sens.fit.warnings + (sens.tails.warnings if sens.tails else []):
            _echo(f"    warning: {w}", err=True)
    _echo(res.verdict.text)
    if res.spread:
        _echo(f"spread of beta over the sets A: {res.spread['spread']:.4f} "
              f"(std {res.spread['std']:.4f})")
    for note in res.notes:
        _echo(f"note: {note}", err=True)
    _echo(f"study wall time {res.wall_s:.1f} s")


def rows(job, result, attrs, section):
    """One row per level of a study, keyed by its setting: the paper's β at the level it
    applies to (every level when ``job.paper_setting`` is None: the paper's claim holds for all
    of them), and one for the study's verdict (info: the paper prints none)."""
    from ..io.hdf5 import read_datasets
    from ..paper import paper, source

    a = attrs
    d = read_datasets(result, "setting", "beta", "beta_stderr", "beta_subset_stderr")
    setting, beta, err, sub = d["setting"], d["beta"], d["beta_stderr"], d["beta_subset_stderr"]
    labels = json.loads(a["labels"])
    title = job.caption.split(":")[0]
    out = []
    for k, label in enumerate(labels):
        at_paper = job.paper is not None and (job.paper_setting is None
                                              or float(setting[k]) == job.paper_setting)
        se = float(err[k])
        row = Row(f"{job.id}:{float(setting[k]):g}", section, f"β {title}, {label}",
                  float(beta[k]), stderr=se, settings=settings_of(a),
                  note=f"error from 4 subsets of A: {sub[k]:.3f}")
        if job.paper is not None:
            row.paper = paper(job.paper) if at_paper else None
        if at_paper:
            row.band = band_around(paper(job.paper), job.tol, stderr=se)
            row.evidence = (f"the paper's {job.paper} ({source(job.paper)}) ± ({job.tol:g} + "
                            f"{N_SIGMA:g} σ)")
        out.append(row)
    spread = json.loads(a.get("spread", "{}") or "{}")
    if a["kind"] == "segments":  # the sets A together: their weighted mean and its error
        import numpy as np

        e = np.asarray(err, float)
        e = e[np.isfinite(e) & (e > 0)]
        value = spread.get("weighted_mean", float("nan"))
        se = float(1.0 / np.sqrt(np.sum(1.0 / e ** 2))) if len(e) else None
    else:  # the last (largest) setting
        value, se = float(beta[-1]), float(err[-1])
    note = str(a["verdict_text"])
    if job.paper_setting is not None and job.paper_setting not in set(map(float, setting)):
        note += f"; the paper's β is at {job.paper_setting:g}, not among the levels"
    out.append(Row(f"{job.id}:verdict", section, f"{title}: verdict ({a['verdict']})", value,
                   stderr=se, settings=settings_of(a), note=note))
    return out


COMMAND = Command(
    order=50,
    figures=(".study.png",), read=read,
    name="study", suffix=".study.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows, keeps=keeps, lasting=lasting, extras=extras,
    help="beta at several settings (the config's study table: horizon, rtol, sample_size or "
         "segments) with a verdict; write <name>.study.h5 and .png.  Finished levels are kept "
         "and reused: a longer horizon continues the stored trajectories, each nested n_pt "
         "adds only its new points (or takes them from a psc result: study.reuse).")
