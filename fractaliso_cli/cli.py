"""The command line: thin Typer commands (load config → run experiment → write → plot).

Heavy modules are imported inside the commands so that `fractaliso --help` is instant.
Exit codes: 0 success, 1 a computation failed, 2 bad input (config or options), 130 interrupted.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Asymptotic phases, fractal isochrons and phase sensitivity of "
                       "limit-cycle systems (Mauroy & Mezić).")

ConfigArg = Annotated[Path, typer.Argument(help="experiment config (.toml, .yaml or .yml)")]
QuickOpt = Annotated[bool, typer.Option("--quick", help="use the config's reduced profile "
                                                          "[profiles.quick]")]
ProfileOpt = Annotated[str | None, typer.Option(
    "--profile", help="use the named profile of the config (e.g. paper); with --quick, the "
                      "quick profile is merged over it")]
OutOpt = Annotated[Path, typer.Option("--out", help="folder for the result files")]
WorkersOpt = Annotated[int | None, typer.Option("--workers", min=1,
                                                   help="cores to use (default: all)")]
ProgressOpt = Annotated[bool, typer.Option("--progress/--no-progress",
                                           help="show progress on long runs")]
SchedulerOpt = Annotated[str | None, typer.Option(
    "--scheduler", help="send the chunks to the dask.distributed scheduler at this address")]
FreshOpt = Annotated[bool, typer.Option(
    "--fresh", help="discard an existing checkpoint instead of resuming from it")]


class Terminated(Exception):
    """SIGTERM (e.g. from a batch system), turned into an exception so that the run stops
    cleanly; finished chunks are already in the checkpoint."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _fail(message: str, code: int) -> None:
    typer.echo(f"fractaliso: {message}", err=True)
    raise typer.Exit(code)


def _profile_name(quick: bool, profile: str | None) -> str | None:
    """The profiles to merge, e.g. "paper+quick" for --profile paper --quick."""
    names = [p for p in (profile or "").split("+") if p]
    if quick and "quick" not in names:
        names.append("quick")  # --profile paper --quick: the paper's settings at CI size
    return "+".join(names) or None


def _load(config: Path, quick: bool, profile: str | None):
    from .config import ConfigError, load_config

    chosen = _profile_name(quick, profile)
    try:
        cfg, text = load_config(config, chosen)
    except ConfigError as exc:
        _fail(str(exc), 2)
    return cfg, text, chosen


def _out_path(out: Path, name: str, suffix: str) -> Path:
    from .config.options import check_out_dir

    check_out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    return out / f"{name}{suffix}"


@app.command("models")
def models_cmd(
    config: Annotated[Path | None, typer.Option(
        "--config", help="show the model of this config as the tool understands it (for a "
                         "user-defined model: its parsed equations and derived Jacobian)")] = None,
    quick: QuickOpt = False, profile: ProfileOpt = None,
) -> None:
    """List the built-in models with their variables, parameters and paper defaults; with
    --config, show that config's model (user-defined: parsed equations, derived Jacobian)."""
    if config is not None:
        cfg, _, _ = _load(config, quick, profile)
        from .experiments.common import resolve_model
        from .models.user import describe_model

        typer.echo(describe_model(*resolve_model(cfg)))
        return
    from .models import all_models

    for m in all_models():
        typer.echo(f"{m.name}  ({m.kind}) {m.title}")
        typer.echo(f"    {m.summary}")
        typer.echo(f"    variables: {', '.join(m.variables)}"
                   + (f"   (mod: {', '.join(f'{k} mod {v:g}' for k, v in m.moduli.items())})"
                      if m.moduli else ""))
        typer.echo("    parameters: " + ", ".join(f"{k}={v:g}" for k, v in m.parameters.items()))
        typer.echo(f"    observable g = {m.observable}, omega0 (paper) = {m.omega0_paper:g}, "
                   f"horizon T = {m.horizon:g}, window = {m.window}, rtol = {m.rtol:g}")


@app.command("cycle")
def cycle_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
              out: OutOpt = Path("outputs")) -> None:
    """Find the limit cycle (or invariant circle): T0, omega0, variable ranges, phase points."""
    cfg, text, chosen = _load(config, quick, profile)
    from .analysis.cycle import CycleNotFound
    from .config import resolved_json
    from .experiments.common import find_cycle, resolve_model
    from .io.results import write_cycle

    model, params = resolve_model(cfg)
    try:
        cyc = find_cycle(cfg, model, params)
    except (CycleNotFound, ValueError) as exc:
        _fail(f"no cycle found: {exc}", 1)
    unit = "iterations" if model.kind == "map" else "time units"
    typer.echo(f"{model.title}: {'invariant circle' if model.kind == 'map' else 'limit cycle'}")
    typer.echo(f"  period T0        = {cyc.period:.12g} {unit}"
               + (f"  (rotation number nu0 = {1.0 / cyc.period:.12g})" if model.kind == "map"
                  else ""))
    typer.echo(f"  omega0 computed  = {cyc.omega0:.12g}")
    import math

    if math.isfinite(model.omega0_paper):
        typer.echo(f"  omega0 paper     = {model.omega0_paper:.12g}   (relative difference "
                   f"{(model.omega0_paper - cyc.omega0) / cyc.omega0:+.2e})")
    else:
        typer.echo("  omega0 paper     = not given (a user model without omega0)")
    if model.reference is not None and not cfg.model.parameters:
        ref = model.reference
        typer.echo(f"  omega0 reference = {ref.omega0:.12g}   ({ref.source})")
    for name, (lo, hi) in zip(model.variables, cyc.ranges):
        typer.echo(f"  {name:>3} range on cycle: [{lo:.8g}, {hi:.8g}]  (length {hi - lo:.8g})")
    typer.echo(f"  point on cycle: ({', '.join(f'{v:.10g}' for v in cyc.point)})")
    path = write_cycle(_out_path(out, cfg.name, ".cycle.h5"), cyc, model=model,
                       omega0_paper=model.omega0_paper, config_text=text,
                       config_json=resolved_json(cfg), profile=chosen,
                       reference=None if cfg.model.parameters else model.reference)
    typer.echo(f"wrote {path}")


@app.command("phase")
def phase_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
              out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
              scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
              progress: ProgressOpt = True) -> None:
    """Compute the asymptotic phase on a grid; write <name>.h5 and <name>.png.

    Finished chunks are checkpointed beside the result: re-running the same command after an
    interruption computes only what is missing.
    """
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.grid is None:
        _fail(f"config error in {config}: field 'grid': the phase command needs a [grid] "
              "table with [grid.axes.<variable>] entries", 2)
    from .config import resolved_json
    from .experiments import phase
    from .io.results import write_phase
    from .plots.phase import plot_phase, save

    res, h5 = _checkpointed_result(
        config, out, cfg.name, ".h5",
        lambda path: phase.run(cfg, workers=workers, scheduler=scheduler, checkpoint_for=path,
                               fresh=fresh, progress=progress),
        lambda path, res: write_phase(path, res, config_text=text,
                                      config_json=resolved_json(cfg), profile=chosen))
    fig = plot_phase(res, title=cfg.plot.title, isochrons=cfg.plot.isochrons,
                     show_cycle=cfg.plot.show_cycle, cmap=cfg.plot.cmap, markers=cfg.plot.markers)
    png = _out_path(out, cfg.name, ".png")
    save(fig, png, dpi=cfg.plot.dpi)
    if res.problem.adaptive:
        from .plots.phase import plot_horizon_map

        save(plot_horizon_map(res), _out_path(out, cfg.name, ".horizon.png"), dpi=cfg.plot.dpi)
    n = res.phase.size
    typer.echo(res.summary, err=True)
    _report_check(res.check)
    if res.problem.adaptive:
        import numpy as np

        settled = int(np.count_nonzero(res.converged == 1))
        typer.echo(f"adaptive horizon: {settled}/{n} phases settled to "
                   f"{res.problem.settle_tol:g} rad; horizon used median "
                   f"{np.nanmedian(res.horizon):.6g}, max {np.nanmax(res.horizon):.6g} "
                   f"(map: {cfg.name}.horizon.png)")
    typer.echo(f"omega0 = {res.problem.omega0:.10g} ({res.omega0_source}); "
               f"{n - res.n_failed}/{n} phases, {res.n_failed} outside the basin or failed")
    typer.echo(f"wrote {h5} and {png}")


@app.command("psc")
def psc_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
            out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
            scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
            progress: ProgressOpt = True) -> None:
    """Phase sensitivity coefficient beta = 1 - alpha on the set A of [psc]; write
    <name>.psc.h5 and <name>.psc.png (checkpointed and resumable like phase)."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.psc is None:
        _fail(f"config error in {config}: field 'psc': the psc command needs a [psc] table "
              "with [psc.segment] (variable, start, stop, num, fixed) and direction", 2)
    if cfg.psc.segment is None:
        _fail(f"config error in {config}: field 'psc.segment': the psc command needs one set "
              "A; this config gives its sets A in [study]: run `fractaliso study` on it", 2)
    from .config import resolved_json
    from .experiments import psc
    from .io.results import write_psc
    from .plots.phase import save
    from .plots.psc import plot_psc

    res, h5 = _checkpointed_result(
        config, out, cfg.name, ".psc.h5",
        lambda path: psc.run(cfg, workers=workers, scheduler=scheduler, checkpoint_for=path,
                             fresh=fresh, progress=progress),
        lambda path, res: write_psc(path, res, config_text=text,
                                    config_json=resolved_json(cfg), profile=chosen))
    png = _out_path(out, cfg.name, ".psc.png")
    save(plot_psc(res), png, dpi=cfg.plot.dpi)
    s = res.sensitivity
    typer.echo(res.stats.summary, err=True)
    _report_check(res.check)
    ref = f"   (paper: {res.reference_beta:.2f})" if res.reference_beta is not None else ""
    typer.echo(f"beta = {s.beta:.4f} +- {s.fit.stderr:.4f}{ref}")
    typer.echo(f"alpha = {s.alpha:.5f} (first estimator, fit over epsilon in "
               f"[{s.fit.eps_range[0]:.2e}, {s.fit.eps_range[1]:.2e}], {s.fit.decades:.1f} "
               f"decades)")
    for d, fm in zip(s.delta_theta, s.fits_mdelta):
        typer.echo(f"alpha = {fm.slope:.5f} +- {fm.stderr:.4f} (second estimator, "
                   f"delta_theta = {d:g})")
    typer.echo(f"{s.n_valid}/{s.n_total} sample points in the basin")
    if s.tails is not None:
        typer.echo(f"alpha error from 4 interleaved subsets of A: "
                   f"{s.tails.alpha_subset_stderr:.4f} (bootstrap: {s.fit.stderr:.4f})")
    if res.placement is not None:
        placed = res.placement.proposals[cfg.psc.placement.rank - 1]
        typer.echo(f"set A placed automatically: {placed.describe()}")
        _write_placement(res.placement, out, cfg, text, chosen, cfg.psc.placement.rank)
    for w in s.fit.warnings + (s.tails.warnings if s.tails else []):
        typer.echo(f"warning: {w}; the estimate may not be trustworthy", err=True)
    typer.echo(f"wrote {h5} and {png}")


def _write_placement(found, out: Path, cfg, text: str, chosen: str | None, rank: int) -> Path:
    from .config import resolved_json
    from .execution.checkpoint import remove_checkpoint
    from .io.study_results import write_placement
    from .plots.phase import save
    from .plots.study import plot_placement

    h5 = write_placement(_out_path(out, cfg.name, ".place.h5"), found, config_text=text,
                         config_json=resolved_json(cfg), profile=chosen)
    remove_checkpoint(h5)
    save(plot_placement(found, chosen=rank), _out_path(out, cfg.name, ".place.png"),
         dpi=cfg.plot.dpi)
    return h5


@app.command("place")
def place_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
              out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
              scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
              progress: ProgressOpt = True) -> None:
    """Propose sets A for psc: compute the coarse phase field of [psc.placement], find its
    high-phase-variation set and rank segments through it; write <name>.place.h5/.png."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.psc is None or cfg.psc.placement is None:
        _fail(f"config error in {config}: field 'psc.placement': the place command needs a "
              "[psc.placement] table with a 2-D [psc.placement.grid] (axes, fixed)", 2)
    from .experiments import placement

    found, h5 = _checkpointed_result(
        config, out, cfg.name, ".place.h5",
        lambda path: placement.run(cfg, workers=workers, scheduler=scheduler,
                                   checkpoint_for=path, fresh=fresh, progress=progress),
        lambda path, found: _write_placement(found, out, cfg, text, chosen,
                                             cfg.psc.placement.rank))
    typer.echo(found.stats.summary, err=True)
    for k, p in enumerate(found.proposals, 1):
        typer.echo(f"{k}. {p.describe()}")
    typer.echo(f"wrote {h5} and {h5.with_suffix('.png')}")


@app.command("study")
def study_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
              out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
              scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
              progress: ProgressOpt = True) -> None:
    """beta at several settings ([study]: horizon, rtol, sample_size or segments) with a verdict;
    write <name>.study.h5 and .png.  Finished levels are kept and reused: a longer horizon
    continues the stored trajectories, a larger nested n_pt adds only the new points."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.study is None:
        _fail(f"config error in {config}: field 'study': the study command needs a [study] "
              "table with kind = \"horizon\", \"rtol\", \"sample_size\" or \"segments\"", 2)
    from .config import resolved_json
    from .experiments import study
    from .io.study_results import write_study
    from .plots.phase import save
    from .plots.study import plot_study

    res, h5 = _checkpointed_result(
        config, out, cfg.name, ".study.h5",
        lambda path: study.run(cfg, result_path=path, workers=workers, scheduler=scheduler,
                               fresh=fresh, progress=progress),
        lambda path, res: write_study(path, res, config_text=text,
                                      config_json=resolved_json(cfg), profile=chosen))
    png = _out_path(out, cfg.name, ".study.png")
    save(plot_study(res), png, dpi=cfg.plot.dpi)
    ref = f"   (paper: beta = {res.reference_beta:.2f})" if res.reference_beta is not None else ""
    typer.echo(f"{cfg.name}: {res.kind} study{ref}")
    for lv in res.levels:
        sens = lv.sensitivity
        sub = sens.tails.alpha_subset_stderr if sens.tails else float("nan")
        cost = f"{lv.wall_s:.1f} s" + (" when computed" if lv.how == "reused" else "") \
            if lv.wall_s or lv.how != "reused" else "cost not recorded"
        typer.echo(f"  {lv.label:<18} beta = {sens.beta:.4f} +- {sens.fit.stderr:.4f} "
                   f"(subsets {sub:.4f})  n_valid {sens.n_valid}  [{lv.how}, {cost}]")
        for w in sens.fit.warnings + (sens.tails.warnings if sens.tails else []):
            typer.echo(f"    warning: {w}", err=True)
    typer.echo(res.verdict.text)
    if res.spread:
        typer.echo(f"spread of beta over the sets A: {res.spread['spread']:.4f} "
                   f"(std {res.spread['std']:.4f})")
    for note in res.notes:
        typer.echo(f"note: {note}", err=True)
    if res.placement is not None:
        _write_placement(res.placement, out, cfg, text, chosen,
                         1 if res.kind == "segments" else cfg.psc.placement.rank)
    typer.echo(f"study wall time {res.wall_s:.1f} s")
    typer.echo(f"wrote {h5} and {png}")


@app.command("overlay")
def overlay_cmd(output: Annotated[Path, typer.Argument(help="the PNG to write")],
                results: Annotated[list[Path], typer.Argument(help="psc result files (.psc.h5)")],
                title: Annotated[str | None, typer.Option(help="figure title")] = None) -> None:
    """Draw several psc results in one figure (paper Figs. 10 and 11)."""
    from .io.results import read_psc_curve
    from .plots.phase import save
    from .plots.psc import plot_overlay

    curves = []
    for path in results:
        try:
            curves.append(read_psc_curve(path))
        except (OSError, KeyError) as exc:
            _fail(f"{path} is not a readable psc result file ({exc})", 2)
    curves.sort(key=lambda c: c["beta"])
    output.parent.mkdir(parents=True, exist_ok=True)
    save(plot_overlay(curves, title=title), output)
    for c in curves:
        typer.echo(f"{c['label']}: beta = {c['beta']:.3f} +- {c['alpha_stderr']:.3f}"
                   + (f" (paper {c['beta_paper']:.2f})" if c["beta_paper"] is not None else ""))
    typer.echo(f"wrote {output}")


@app.command("ftle")
def ftle_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
             out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
             scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
             progress: ProgressOpt = True,
             compare: Annotated[Path | None, typer.Option(
                 "--compare", help="a phase result of the same grid to draw beside it")] = None
             ) -> None:
    """Largest finite-time Lyapunov exponent on the config's grid; <name>.ftle.h5/.png."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.ftle is None or cfg.grid is None:
        _fail(f"config error in {config}: field 'ftle': the ftle command needs an [ftle] table "
              "(horizon, optional threshold) and a [grid]", 2)
    import numpy as np

    from .config import resolved_json
    from .experiments import ftle
    from .io.results import read_phase_grid, write_ftle
    from .plots.ftle import plot_ftle
    from .plots.phase import save

    res, h5 = _checkpointed_result(
        config, out, cfg.name, ".ftle.h5",
        lambda path: ftle.run(cfg, workers=workers, scheduler=scheduler, checkpoint_for=path,
                              fresh=fresh, progress=progress),
        lambda path, res: write_ftle(path, res, config_text=text,
                                     config_json=resolved_json(cfg), profile=chosen))
    phase = None
    if compare is not None:
        try:
            phase = read_phase_grid(compare)
        except (OSError, KeyError) as exc:
            _fail(f"option --compare: cannot read the phase result {compare} ({exc})", 2)
    elif cfg.ftle.compare_phase:
        # The config's phase result, looked for beside this result first (as --out moves both).
        wanted = Path(cfg.ftle.compare_phase)
        found = next((p for p in (out / wanted.name, wanted) if p.exists()), None)
        if found is None:
            typer.echo(f"note: no phase result {wanted} to draw beside the FTLE field (run "
                       "`fractaliso phase` on the same config first)", err=True)
        else:
            phase = read_phase_grid(found)
    orbit = None
    if res.model.kind == "map" and cfg.plot.show_cycle:
        from .experiments.common import find_cycle, resolve_model

        model, params = resolve_model(cfg)
        orbit = find_cycle(cfg, model, params).points
    png = _out_path(out, cfg.name, ".ftle.png")
    save(plot_ftle(res, phase=phase, orbit=orbit), png, dpi=cfg.plot.dpi)
    typer.echo(res.stats.summary, err=True)
    finite = res.ftle[np.isfinite(res.ftle)]
    typer.echo(f"largest FTLE over T = {res.horizon:g}: min {finite.min():.4g}, median "
               f"{np.median(finite):.4g}, max {finite.max():.4g}")
    if res.threshold is not None:
        typer.echo(f"fraction above {res.threshold:g}: {np.mean(finite > res.threshold):.4f}")
    typer.echo(f"wrote {h5} and {png}")


@app.command("trajectories")
def trajectories_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
                     out: OutOpt = Path("outputs")) -> None:
    """Integrate the [trajectories] initial conditions, store them and their asymptotic
    phases, and draw them (paper Fig. 3); <name>.traj.h5/.png."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.trajectories is None:
        _fail(f"config error in {config}: field 'trajectories': the trajectories command "
              "needs a [trajectories] table (initial, t_end)", 2)
    from .config import resolved_json
    from .experiments import ftle
    from .io.results import write_trajectories
    from .plots.ftle import plot_trajectories
    from .plots.phase import save

    res = ftle.run_trajectories(cfg)
    h5 = write_trajectories(_out_path(out, cfg.name, ".traj.h5"), res, config_text=text,
                            config_json=resolved_json(cfg), profile=chosen)
    png = _out_path(out, cfg.name, ".traj.png")
    save(plot_trajectories(res, title=cfg.plot.title), png, dpi=cfg.plot.dpi)
    for label, th in zip(res.labels, res.phase):
        typer.echo(f"{label}: asymptotic phase {th:.6f} rad")
    typer.echo(f"wrote {h5} and {png}")


@app.command("reproduce")
def reproduce_cmd(
        quick: QuickOpt = False,
        only: Annotated[list[str] | None, typer.Option(
            "--only", help="sections to run: II, III, IV, V, D (repeatable)")] = None,
        out: Annotated[Path | None, typer.Option(
            "--out", help="folder for results and report (default outputs/reproduce[-quick])")
        ] = None,
        root: Annotated[Path, typer.Option(help="the project folder holding configs/")] = Path("."),
        record_expectations: Annotated[bool, typer.Option(
            "--record-expectations", hidden=True,
            help="store this --quick run's values as the expectations CI checks")] = False,
        report_only: Annotated[bool, typer.Option(
            "--report-only", help="run nothing: report from the results already in --out "
                                  "(absent ones are rows marked missing)")] = False,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
) -> None:
    """Run every shipped paper config and write report.md, report.html and report.json
    (paper vs fractaliso); exit 1 if a row is outside its tolerance.  Results already in
    --out for the same config and profile are reused."""
    import json
    import signal
    import time
    from dataclasses import asdict

    from .reproduce import runner
    from .reproduce.catalog import SECTIONS
    from .reproduce.ledger import Ledger
    from .reproduce.report import SectionCost, judge_all, to_html, to_json, to_markdown

    if not (root / "configs").is_dir():
        _fail(f"no configs/ folder in {root.resolve()}: run from the project folder or give "
              "--root", 2)
    try:
        jobs = runner.select(only)
    except ValueError as exc:
        _fail(f"option --only: {exc}", 2)
    out = out or Path("outputs") / ("reproduce-quick" if quick else "reproduce")
    out.mkdir(parents=True, exist_ok=True)
    ledger = Ledger(out)
    t0 = time.perf_counter()
    rows, figures, costs = [], [], {}
    for k, job in enumerate(jobs, 1):
        try:
            run = runner.run_job(job, out, quick, root, dry=report_only, ledger=ledger,
                                 on_start=lambda log, k=k, job=job: typer.echo(
                                     f"[{k}/{len(jobs)}] {job.id}: running (log: {log})",
                                     err=True), workers=workers, scheduler=scheduler)
        except (KeyboardInterrupt, Terminated, runner.JobInterrupted) as exc:
            code = 143 if isinstance(exc, Terminated) or \
                getattr(exc, "returncode", 0) in (143, -signal.SIGTERM) else 130
            typer.echo(f"\nfractaliso: interrupted in job {k} of {len(jobs)} ({job.id}); the "
                       f"{k - 1} finished jobs, the finished chunks of this one and their "
                       f"compute time ({ledger.path}) are kept in {out}; run the same command "
                       "again to resume", err=True)
            raise typer.Exit(code) from None
        state = ("reused" if run.reused else "not computed" if run.skipped else
                 "ok" if run.ok else f"FAILED (log: {run.log})")
        typer.echo(f"[{k}/{len(jobs)}] {job.id}: {state} {run.seconds:.1f} s", err=True)
        c = costs.setdefault(job.section, SectionCost(job.section))
        c.this_run_s += run.seconds
        c.jobs += 1
        if run.cost is not None:
            c.recorded += 1
            c.wall_s += run.cost.wall_s
            c.cpu_s += run.cost.cpu_s
        r, f = runner.rows_for(run)
        rows += r
        figures += f
    if record_expectations and quick:
        # before the expectations replace the rows' targets and standard errors
        runner.record_expectations(rows)
        typer.echo(f"recorded expectations in {runner.EXPECTATIONS}", err=True)
    if quick:
        expected = json.loads(runner.EXPECTATIONS.read_text()) \
            if runner.EXPECTATIONS.exists() else {}
        runner.apply_expectations(rows, expected)
    judge_all(rows)
    wall = time.perf_counter() - t0
    cost_list = list(costs.values())
    title = "fractaliso: Mauroy & Mezić, \"Extreme phase sensitivity in systems with fractal " \
            "isochrons\", reproduced" + (" (quick profile)" if quick else "")
    recorded = sum(c.wall_s for c in cost_list)
    n_recorded, n_jobs = sum(c.recorded for c in cost_list), sum(c.jobs for c in cost_list)
    preamble = (f"Generated by `fractaliso reproduce{' --quick' if quick else ''}` in {wall:.0f} s"
                f" ({', '.join(f'{c.section}: {c.this_run_s:.0f} s' for c in cost_list)}); the "
                f"results took {recorded:.0f} s to compute"
                + (" in all" if n_recorded == n_jobs else
                   f" ({n_recorded} of {n_jobs} jobs have a record)")
                + " (Compute time, below). "
                + ("Quick rows are judged against stored expectations "
                   "(fractaliso_cli/reproduce/quick_expected.json), not the paper."
                   if quick else "Rows are judged against the paper's value or an independent "
                   "reference, within the tolerance the method allows."))
    (out / "report.md").write_text(to_markdown(rows, figures, title=title, preamble=preamble,
                                               costs=cost_list))
    (out / "report.html").write_text(to_html(rows, figures, title=title, preamble=preamble,
                                             root=out, costs=cost_list))
    (out / "report.json").write_text(to_json(
        rows, figures, quick=quick, wall_s=wall, sections={c.section: SECTIONS[c.section]
                                                           for c in cost_list},
        section_seconds={c.section: c.this_run_s for c in cost_list},
        section_costs={c.section: asdict(c) for c in cost_list}))
    failed = [r for r in rows if r.failed]
    typer.echo(f"{len(rows)} rows: {sum(r.verdict == 'ok' for r in rows)} ok, "
               f"{sum(r.verdict == 'explained' for r in rows)} explained, "
               f"{sum(r.verdict == 'info' for r in rows)} info, "
               f"{sum(r.verdict == 'n/a' for r in rows)} n/a, {len(failed)} failed; "
               f"wrote {out / 'report.md'}, report.html, report.json ({wall:.0f} s)")
    if failed:
        typer.echo("outside tolerance: " + ", ".join(r.id for r in failed), err=True)
        raise typer.Exit(1)


def _report_check(check) -> None:
    if check is None:
        return
    typer.echo(check.summary(), err=not check.passed)
    if not check.passed:
        typer.echo("warning: phases are not converged at these settings; tighten rtol or "
                   "lengthen the horizon (or see --profile)", err=True)


@app.command("prc")
def prc_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
            out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
            scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
            progress: ProgressOpt = True) -> None:
    """Finite phase response curve Z_e(theta) = Theta(x(theta) + e) - theta on the cycle (Fig.
    12) and the box-counting dimension of its graph; write <name>.prc.h5 and <name>.prc.png
    (checkpointed and resumable like phase)."""
    cfg, text, chosen = _load(config, quick, profile)
    if cfg.prc is None:
        _fail(f"config error in {config}: field 'prc': the prc command needs a [prc] table "
              "with direction (and amplitude, points, optionally [prc.closeup])", 2)
    from .config import resolved_json
    from .experiments import prc
    from .io.prc_results import write_prc
    from .plots.phase import save
    from .plots.prc import plot_prc

    res, h5 = _checkpointed_result(
        config, out, cfg.name, ".prc.h5",
        lambda path: prc.run(cfg, workers=workers, scheduler=scheduler, checkpoint_for=path,
                             fresh=fresh, progress=progress, config_dir=config.parent),
        lambda path, res: write_prc(path, res, config_text=text,
                                    config_json=resolved_json(cfg), profile=chosen))
    png = _out_path(out, cfg.name, ".prc.png")
    save(plot_prc(res, title=cfg.plot.title), png, dpi=cfg.plot.dpi)
    typer.echo(res.stats.summary, err=True)
    for w in res.warnings:
        typer.echo(f"warning: {w}", err=True)
    _report_check(res.check)
    if res.problem.adaptive:
        import numpy as np

        typer.echo(f"adaptive horizon: {int(np.count_nonzero(res.converged == 1))}/"
                   f"{len(res.converged)} phases settled to {res.problem.settle_tol:g} rad; "
                   f"horizon used median {np.nanmedian(res.horizon_used):.6g}, max "
                   f"{np.nanmax(res.horizon_used):.6g}")
    typer.echo(f"omega0 = {res.problem.omega0:.10g} ({res.omega0_source}); on-cycle check: "
               f"max |Theta(x(theta)) - theta| = {res.check_error:.2e} rad over "
               f"{len(res.check_theta)} points; Z relative to "
               f"{'theta' if res.reference_kind == 'theta' else 'the computed Theta(x(theta))'}")
    ref = (f"1 + beta = {1 + res.beta:.3f} (beta from {res.beta_source})"
           if res.beta is not None else "no beta to compare (set prc.beta or prc.psc_result)")
    for curve, name in ((res.full, "full cycle"), (res.closeup, "close-up")):
        if curve is None:
            continue
        for k, a in enumerate(res.amplitudes):
            b = curve.box[k]
            dim = f"{b.dimension:.3f} +- {b.stderr:.3f}" if b is not None else "n/a"
            typer.echo(f"{name} [{curve.window[0]:.4g}, {curve.window[1]:.4g}], |e| = {a:g}: "
                       f"{int(curve.status[k].size - (curve.status[k] != 0).sum())}/"
                       f"{curve.status[k].size} phases; box-counting dimension {dim}")
    typer.echo(ref)
    typer.echo(f"wrote {h5} and {png}")


@app.command("network")
def network_cmd(config: ConfigArg, quick: QuickOpt = False, profile: ProfileOpt = None,
                out: OutOpt = Path("outputs"), workers: WorkersOpt = None,
                scheduler: SchedulerOpt = None, fresh: FreshOpt = False,
                progress: ProgressOpt = True) -> None:
    """Network reliability under a common pulse with tiny noise (Fig. 13, Appendix D), for one
    model ([network]) or several ([[members]]); write <name>.network.h5, .md, .csv and .png."""
    import json

    from .config import ConfigError, resolved_json
    from .config.network import load_network

    chosen = _profile_name(quick, profile)
    try:
        spec, text = load_network(config, chosen)
    except ConfigError as exc:
        _fail(str(exc), 2)
    from .experiments import network
    from .io.prc_results import write_network, write_text
    from .plots.network import plot_network
    from .plots.phase import save

    config_json = json.dumps({"members": [json.loads(resolved_json(c)) for c in spec.members]},
                             sort_keys=True)
    res, h5 = _checkpointed_result(
        config, out, spec.name, ".network.h5",
        lambda path: network.run(spec, workers=workers, scheduler=scheduler,
                                 checkpoint_for=path, fresh=fresh, progress=progress),
        lambda path, res: write_network(path, res, config_text=text, config_json=config_json,
                                        profile=chosen))
    md_text = network.markdown_tables(res)
    md = write_text(_out_path(out, spec.name, ".network.md"), md_text)
    csv = write_text(_out_path(out, spec.name, ".network.csv"),
                     "\n".join(network.csv_rows(res)) + "\n")
    png = _out_path(out, spec.name, ".network.png")
    save(plot_network(res, title=spec.plot.title), png, dpi=spec.plot.dpi)
    typer.echo(res.stats.summary, err=True)
    for m in res.members:
        if m.check is not None:
            typer.echo(f"{m.label}: ", nl=False, err=not m.check.passed)
            _report_check(m.check)
    failed = sum(m.n_failed for m in res.members)
    if failed:
        typer.echo(f"warning: {failed} neurons have no phase error (a trajectory escaped or "
                   "failed); they are left out of the statistics", err=True)
    typer.echo(md_text)
    typer.echo(f"wrote {h5}, {md}, {csv} and {png}")


def _checkpointed_result(config: Path, out: Path, name: str, suffix: str, run, write):
    """The shared path of every command that integrates many trajectories.

    ``run(path)`` computes with its finished chunks checkpointed beside the result ``path``;
    interruptions and checkpoint mismatches become clean exits.  ``write(path, res)`` writes
    the result, which then holds the chunks, so the checkpoint is dropped.  Returns (res, h5).
    """
    from .analysis.cycle import CycleNotFound
    from .config import ConfigError
    from .execution.checkpoint import (
        CheckpointMismatch,
        LevelStore,
        checkpoint_folder,
        remove_checkpoint,
    )

    h5_path = _out_path(out, name, suffix)
    try:
        res = run(h5_path)
    except CycleNotFound as exc:
        _fail(f"no cycle found: {exc}", 1)
    except CheckpointMismatch as exc:
        _fail(f"config error in {config}: {exc}", 2)
    except ConfigError as exc:
        _fail(f"config error in {config}: {str(exc).split(': ', 1)[1]}", 2)
    except (KeyboardInterrupt, Terminated) as exc:
        # A study keeps its chunks inside its level store; psc with segment = "auto" keeps the
        # placement field's beside <name>.place.h5.
        folders = [checkpoint_folder(h5_path), LevelStore.root(h5_path),
                   checkpoint_folder(h5_path.with_name(f"{name}.place.h5"))]
        folders = [f for f in folders if f.exists()] or folders[:1]
        saved = sum(1 for f in folders for p in f.rglob("*.npz") if not p.name.startswith("."))
        folder = ", ".join(str(f) for f in folders)
        typer.echo(f"\nfractaliso: interrupted; {saved} finished chunks are kept in {folder}; "
                   "run the same command again to resume", err=True)
        raise typer.Exit(143 if isinstance(exc, Terminated) else 130) from None
    h5 = write(h5_path, res)
    remove_checkpoint(h5_path)
    return res, h5


def main() -> None:
    import signal

    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        app()
    except (KeyboardInterrupt, Terminated) as exc:
        typer.echo("fractaliso: interrupted", err=True)
        sys.exit(143 if isinstance(exc, Terminated) else 130)


if __name__ == "__main__":
    main()
