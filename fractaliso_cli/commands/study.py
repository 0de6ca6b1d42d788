"""`fractaliso study`: β at several settings with a verdict (Sec. IV and V)."""

from __future__ import annotations

import json

from ..results.rows import Row, settings_of
from .base import Command, _echo
from .place import write_placement


def requires(cfg):
    if cfg.study is None:
        return ("field 'study': the study command needs a [study] table with kind = "
                "\"horizon\", \"rtol\", \"sample_size\" or \"segments\"")
    return None


def run(ctx, path):
    from ..experiments import study

    return study.run(ctx.cfg, result_path=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.study import write_study

    write_study(path, res, **ctx.provenance())


def draw(res, ctx):
    from ..plots.figure import save
    from ..plots.study import plot_study

    png = ctx.out_path(".study.png")
    save(plot_study(res), png, dpi=ctx.cfg.plot.dpi)
    return [png]


def show(res, ctx):
    cfg = ctx.cfg
    ref = f"   (paper: beta = {res.reference_beta:.2f})" if res.reference_beta is not None else ""
    _echo(f"{cfg.name}: {res.kind} study{ref}")
    for lv in res.levels:
        sens = lv.sensitivity
        sub = sens.tails.alpha_subset_stderr if sens.tails else float("nan")
        cost = f"{lv.wall_s:.1f} s" + (" when computed" if lv.how == "reused" else "") \
            if lv.wall_s or lv.how != "reused" else "cost not recorded"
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
    if res.placement is not None:
        write_placement(res.placement, ctx,
                        1 if res.kind == "segments" else cfg.psc.placement.rank)
    _echo(f"study wall time {res.wall_s:.1f} s")


def rows(job, result, attrs, section):
    """One row per level of a study (the paper's value beside the level it applies to) and
    one for the verdict."""
    from ..io.hdf5 import read_datasets

    a = attrs
    d = read_datasets(result, "setting", "beta", "beta_stderr", "beta_subset_stderr")
    setting, beta, err, sub = d["setting"], d["beta"], d["beta_stderr"], d["beta_subset_stderr"]
    labels = json.loads(a["labels"])
    title = job.caption.split(":")[0]
    out = []
    for k, label in enumerate(labels):
        at_paper = job.paper_setting is not None and float(setting[k]) == job.paper_setting
        out.append(Row(f"{job.id}:{k}", section, f"β {title}, {label}", float(beta[k]),
                       stderr=float(err[k]), paper=job.beta_paper if at_paper else None,
                       target=job.beta_paper if at_paper else None,
                       tol_abs=job.beta_tol, settings=settings_of(a),
                       explained=bool(job.explained),
                       note=f"error from 4 subsets of A: {sub[k]:.3f}"
                            + (f"; {job.explained}" if at_paper and job.explained else "")))
    spread = json.loads(a.get("spread", "{}") or "{}")
    if a["kind"] == "segments":  # the sets A together: their weighted mean
        value, se = spread.get("weighted_mean", float("nan")), None
    else:  # the last (largest) setting
        value, se = float(beta[-1]), float(err[-1])
    matched = job.paper_setting is not None and job.paper_setting in set(map(float, setting))
    note = str(a["verdict_text"])
    if job.beta_paper is not None and not matched:
        note += f"; the paper's beta is at {job.paper_setting:g}, not among the levels"
    out.append(Row(f"{job.id}:verdict", section, f"{title}: verdict ({a['verdict']})", value,
                   stderr=se, settings=settings_of(a), note=note,
                   paper=None if matched else job.beta_paper))
    return out


COMMAND = Command(
    name="study", suffix=".study.h5", requires=requires, run=run, write=write, draw=draw,
    show=show, rows=rows,
    help="beta at several settings (the config's study table: horizon, rtol, sample_size or "
         "segments) with a verdict; write <name>.study.h5 and .png.  Finished levels are kept "
         "and reused: a longer horizon continues the stored trajectories, a larger nested "
         "n_pt adds only the new points.")
