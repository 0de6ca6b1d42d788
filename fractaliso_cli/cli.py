"""The command line: the declared commands (:mod:`fractaliso_cli.commands`) as Typer commands,
plus ``models``, ``overlay`` and ``reproduce``.

Heavy modules are imported inside the commands so that `fractaliso --help` is instant.
Exit codes: 0 success, 1 a computation failed, 2 bad input (config or options), 130 interrupted
(SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path
from typing import Annotated

import typer

from .commands import COMMANDS, Command
from .commands.signals import Terminated, on_sigterm


class _FlagsTakeNoValue:
    """Flags (--quick, --force, --help, --progress/--no-progress) shown in --help without a
    value type: Typer would print ``<bool>`` beside them, as if they took a value."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for param in params:
            if getattr(param, "is_flag", False) and param.metavar is None:
                param.metavar = ""
        return params


class _Command(_FlagsTakeNoValue, typer.core.TyperCommand):
    pass


class _Group(_FlagsTakeNoValue, typer.core.TyperGroup):
    pass


app = typer.Typer(cls=_Group, add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  help="Asymptotic phases, fractal isochrons and phase sensitivity of "
                       "limit-cycle systems (Mauroy & Mezić).")

ConfigArg = Annotated[Path, typer.Argument(help="experiment config (.toml, .yaml or .yml)")]
QuickOpt = Annotated[bool, typer.Option("--quick", help="use the config's reduced profile "
                                                          "(profiles.quick)")]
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
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="recompute even when the result in --out is up to date (the same resolved "
                    "config, computed by the same code)")]


def _version(value: bool) -> None:
    if value:
        from . import __version__
        from .io.provenance import git_revision

        typer.echo(f"fractaliso {__version__} (revision {git_revision()})")
        raise typer.Exit(0)


@app.callback()
def _main(version: Annotated[bool, typer.Option(
        "--version", callback=_version, is_eager=True,
        help="print the version and the revision, and exit")] = False) -> None:
    """Asymptotic phases, fractal isochrons and phase sensitivity of limit-cycle systems
    (Mauroy & Mezić)."""


def _fail(message: str, code: int) -> None:
    typer.echo(f"fractaliso: {message}", err=True)
    raise typer.Exit(code)


def _profile_name(quick: bool, profile: str | None) -> str | None:
    """The profiles to merge, e.g. "paper+quick" for --profile paper --quick."""
    names = [p for p in (profile or "").split("+") if p]
    if quick and "quick" not in names:
        names.append("quick")  # --profile paper --quick: the paper's settings at CI size
    return "+".join(names) or None


def _load(config: Path, quick: bool, profile: str | None, command: Command | None = None):
    from .commands import load
    from .config import ConfigError

    chosen = _profile_name(quick, profile)
    try:
        cfg, text = load(command or COMMANDS["phase"], config, chosen)
    except ConfigError as exc:
        _fail(str(exc), 2)
    return cfg, text, chosen


def _config_settings(cfg, model) -> str:
    """What the config's [phase] makes of the model's defaults, in one line."""
    ph = cfg.phase
    if ph.omega0 == "computed":
        omega = "computed from the cycle"
    elif ph.omega0 == "paper":
        where = "paper" if cfg.model.kind is None else "model.omega0"
        omega = f"{model.omega0_paper:.12g} ({where})"
    else:
        omega = f"{float(ph.omega0):.12g} (phase.omega0)"
    horizon = ph.horizon if ph.horizon is not None else model.horizon
    rtol = ph.rtol if ph.rtol is not None else model.rtol
    atol = ph.atol if ph.atol is not None else model.atol
    return (f"  this config: g = {ph.observable or model.observable}, omega0 = {omega}, "
            f"horizon T = {horizon:g}{' (adaptive)' if ph.adaptive else ''}, window = "
            f"{ph.window or model.window}, " + ("map" if model.kind == "map" else
                                                 f"{ph.method}, rtol = {rtol:g}, "
                                                 f"atol = {atol:g}"))


def _run_declared(command: Command, config: Path, quick: bool = False,
                  profile: str | None = None, out: Path = Path("outputs"),
                  workers: int | None = None, scheduler: str | None = None,
                  fresh: bool = False, progress: bool = True, force: bool = False,
                  **options) -> None:
    from .commands import CommandError, Context, Interrupted, execute
    from .commands.base import check_options

    check_options(out, scheduler)
    cfg, text, chosen = _load(config, quick, profile, command)
    ctx = Context(config, cfg, text, chosen, out, workers=workers, scheduler=scheduler,
                  fresh=fresh, progress=progress, options=options, force=force)
    try:
        execute(command, ctx)
    except CommandError as exc:
        _fail(exc.message, exc.code)
    except Interrupted as exc:
        typer.echo(exc.message, err=True)
        if _PROCESS["own"]:  # the finished chunks are saved: skip the interpreter's teardown
            from .execution.chunks import exit_now

            exit_now(exc.code)
        raise typer.Exit(exc.code) from None


_PROCESS = {"own": False}  # True when main() runs this process (not a test's CliRunner)


def _typer_command(command: Command):
    """A Typer command for ``command``: the common options (execution options when it
    integrates batches) and its own."""
    P = inspect.Parameter
    params = [P("config", P.POSITIONAL_OR_KEYWORD, annotation=ConfigArg),
              P("quick", P.KEYWORD_ONLY, annotation=QuickOpt, default=False),
              P("profile", P.KEYWORD_ONLY, annotation=ProfileOpt, default=None),
              P("out", P.KEYWORD_ONLY, annotation=OutOpt, default=Path("outputs")),
              P("force", P.KEYWORD_ONLY, annotation=ForceOpt, default=False)]
    if command.batch:
        params += [P("workers", P.KEYWORD_ONLY, annotation=WorkersOpt, default=None),
                   P("scheduler", P.KEYWORD_ONLY, annotation=SchedulerOpt, default=None),
                   P("fresh", P.KEYWORD_ONLY, annotation=FreshOpt, default=False),
                   P("progress", P.KEYWORD_ONLY, annotation=ProgressOpt, default=True)]
    params += [P(o.name, P.KEYWORD_ONLY, annotation=o.annotation, default=o.default)
               for o in command.options]

    def run(**kwargs) -> None:
        _run_declared(command, **kwargs)

    run.__signature__ = inspect.Signature(params, return_annotation=None)
    run.__name__ = f"{command.name}_cmd"
    run.__doc__ = command.help
    return run


@app.command("models", cls=_Command)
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

        model, params = resolve_model(cfg)
        typer.echo(describe_model(model, params))
        typer.echo(_config_settings(cfg, model))
        return
    from .models import all_models

    for m in all_models():
        typer.echo(f"{m.name}  ({m.kind}) {m.title}")
        typer.echo(f"    {m.summary}")
        typer.echo(f"    variables: {', '.join(m.variables)}"
                   + (f"   (mod: {', '.join(f'{k} mod {v:g}' for k, v in m.moduli.items())})"
                      if m.moduli else ""))
        typer.echo("    parameters: " + ", ".join(f"{k}={v:g}" for k, v in m.parameters.items()))
        typer.echo(f"    observable g = {m.observable}, omega0 (paper) = {m.omega0_paper:.12g}, "
                   f"horizon T = {m.horizon:g}, window = {m.window}, rtol = {m.rtol:g}")


for _name in ("cycle", "phase", "psc", "place", "study", "sweep"):
    app.command(_name, cls=_Command)(_typer_command(COMMANDS[_name]))


@app.command("overlay", cls=_Command)
def overlay_cmd(output: Annotated[Path, typer.Argument(help="the PNG to write")],
                results: Annotated[list[Path], typer.Argument(help="psc result files (.psc.h5)")],
                title: Annotated[str | None, typer.Option(help="figure title")] = None) -> None:
    """Draw several psc results in one figure (paper Figs. 10 and 11)."""
    from .commands import CommandError
    from .commands.overlay import draw_overlay

    try:
        curves = draw_overlay(results, output, title=title)
    except CommandError as exc:
        _fail(exc.message, exc.code)
    for c in curves:
        typer.echo(f"{c['label']}: beta = {c['beta']:.3f} +- {c['alpha_stderr']:.3f}"
                   + (f" (paper {c['beta_paper']:.2f})" if c["beta_paper"] is not None else ""))
    typer.echo(f"wrote {output}")


@app.command("schema", cls=_Command)
def schema_cmd(markdown: Annotated[bool, typer.Option(
        "--markdown", help="print the config reference (docs/config.md) instead")] = False
               ) -> None:
    """Print the JSON Schema of experiment configs (for editor completion and checking of TOML
    and YAML configs), or with --markdown the config reference."""
    if markdown:
        from .config.reference import markdown as reference

        typer.echo(reference(), nl=False)
        return
    import json

    from .config import Config

    typer.echo(json.dumps(Config.model_json_schema(), indent=1))


@app.command("plot", cls=_Command)
def plot_cmd(result: Annotated[Path, typer.Argument(help="a result file (.h5) of any command")],
             output: Annotated[Path | None, typer.Option(
                 "-o", "--output", help="the PNG to write (default: beside the result, named "
                                        "as the command names it); any other file the "
                                        "command draws goes beside it")] = None,
             cmap: Annotated[str | None, typer.Option(
                 help="colour map of a phase portrait (default: the config's plot.cmap)")
             ] = None,
             isochrons: Annotated[int | None, typer.Option(
                 min=0, help="isochrons drawn on a phase portrait (default: the config's)")
             ] = None,
             closeups: Annotated[bool | None, typer.Option(
                 "--closeups/--no-closeups", help="mark the config's close-up regions "
                                                  "(plot.closeups) on a phase portrait, or not "
                                                  "(default: as the config says)")] = None
             ) -> None:
    """Redraw the figures of a result file without computing: its config, profile and numbers
    are in the file (phase, cycle, psc, place, study, sweep, ftle, trajectories, prc and
    network results)."""
    from .commands import CommandError
    from .commands.redraw import redraw

    try:
        figures = redraw(result, output, cmap=cmap, isochrons=isochrons, closeups=closeups)
    except CommandError as exc:
        _fail(exc.message, exc.code)
    typer.echo("wrote " + ", ".join(str(p) for p in figures))


@app.command("init", cls=_Command)
def init_cmd(kind: Annotated[str, typer.Argument(help="ode, map, psc or study")],
             path: Annotated[Path | None, typer.Argument(
                 help="the config to write (default: <kind>.toml here)")] = None,
             force: Annotated[bool, typer.Option("--force", help="overwrite an existing file")
                              ] = False) -> None:
    """Write a commented starting config that runs as written: your own ODE or map (phase),
    a phase sensitivity coefficient (psc) or a study."""
    from importlib.resources import files

    kinds = ("ode", "map", "psc", "study")
    if kind not in kinds:
        _fail(f"argument KIND: {kind!r} is not a template; choose from {', '.join(kinds)}", 2)
    path = path or Path(f"{kind}.toml")
    if path.exists() and not force:
        _fail(f"{path} exists; give another path or --force to overwrite it", 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text((files("fractaliso_cli") / "templates" / f"{kind}.toml").read_text())
    command = {"ode": "phase", "map": "phase"}.get(kind, kind)
    typer.echo(f"wrote {path}; run it with: fractaliso {command} {path} --quick")


for _name in ("ftle", "trajectories"):
    app.command(_name, cls=_Command)(_typer_command(COMMANDS[_name]))


def _project_root(root: Path | None) -> Path:
    """--root, else the working directory when it holds configs/, else the project folder the
    package was installed from (an editable install) when that holds configs/, else the
    configs installed with the package (a wheel carries them: setup.py)."""
    if root is not None:
        if not (root / "configs").is_dir():
            _fail(f"option --root: no configs/ folder in {root.resolve()}", 2)
        return root.resolve()
    here = Path(__file__).resolve()
    for candidate in (Path.cwd(), here.parents[1], here.parent):
        if (candidate / "configs").is_dir():
            return candidate
    _fail("no configs/ folder here, in the project the package was installed from, nor "
          "installed with the package: run from the project folder (the checkout holding "
          "configs/) or give --root DIR", 2)
    raise AssertionError  # unreachable


@app.command("reproduce", cls=_Command)
def reproduce_cmd(
        quick: QuickOpt = False,
        only: Annotated[list[str] | None, typer.Option(
            "--only", help="sections to run: II, III, IV, V, D (repeatable); their rows are "
                           "updated within the existing report")] = None,
        out: Annotated[Path | None, typer.Option(
            "--out", help="folder for results and report (default outputs/reproduce[-quick])")
        ] = None,
        root: Annotated[Path | None, typer.Option(
            help="the project folder holding configs/ (default: the working directory if it "
                 "holds configs/, else the project the package was installed from)")] = None,
        record: Annotated[bool, typer.Option(
            "--record", help="with --quick: store this run's values as the expectations CI "
                             "checks (fractaliso_cli/reproduce/quick_expected.json), printing "
                             "a diff per row; a row that moved beyond its quick tolerance, "
                             "appeared or vanished is refused unless named with --accept")
        ] = False,
        accept: Annotated[list[str] | None, typer.Option(
            "--accept", help="with --record: row ids (or patterns such as 'psc:*') whose "
                             "change beyond the limit is accepted (repeatable)")] = None,
        measure_spread: Annotated[bool, typer.Option(
            "--measure-spread", help="with --quick: run again with every CPU-dependent input "
                                     "moved (kernels for a generic CPU, numpy and OpenBLAS "
                                     "at their baseline code) and each phase moved by one "
                                     "ulp, and store each row's distance from its "
                                     "expectation as the spread that widens its band on "
                                     "other platforms (default --out "
                                     "outputs/reproduce-quick-spread)")] = False,
        report_only: Annotated[bool, typer.Option(
            "--report-only", help="run nothing: report from the results already in --out "
                                  "(absent ones are rows marked missing); exit 2, leaving the "
                                  "reports as they are, when --out holds none for this "
                                  "size")] = False,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
) -> None:
    """Run every shipped paper config and write report.md, report.html and report.json
    (report.quick.* with --quick): every quantity beside the paper's value, with the band its
    method allows and the evidence for it; exit 1 if a row is outside its band (or a figure
    fails a check).  Results already in --out for the same config and profile are reused."""
    import json
    import signal
    import time
    from dataclasses import asdict

    from .reproduce import evidence, runner
    from .reproduce import platform as platforms
    from .reproduce.catalog import JOBS, SECTIONS
    from .reproduce.ledger import Ledger
    from .reproduce.report import (
        SectionCost,
        judge_all,
        merge,
        report_stem,
        summary,
        to_html,
        to_json,
        to_markdown,
    )

    if record and not quick:
        _fail("option --record: expectations are recorded from a --quick run", 2)
    if accept and not record:
        _fail("option --accept: only with --record", 2)
    if measure_spread and (not quick or record or report_only):
        _fail("option --measure-spread: with --quick, after the expectations are recorded "
              "(not with --record or --report-only)", 2)
    root = _project_root(root)
    try:
        jobs = runner.select(only)
    except ValueError as exc:
        _fail(f"option --only: {exc}", 2)
    default_out = "reproduce-quick-spread" if measure_spread else \
        "reproduce-quick" if quick else "reproduce"
    out = (out or Path("outputs") / default_out).resolve()
    here, description = platforms.here()
    spread_settings = platforms.perturbed_environment() if measure_spread else None
    job_env = {**spread_settings, "FRACTALISO_CACHE_DIR": str(out / "kernels")} \
        if measure_spread else None
    stem = report_stem(quick)
    if report_only and not out.is_dir():
        _fail(f"--report-only: no folder {out}", 2)
    out.mkdir(parents=True, exist_ok=True)
    ledger = Ledger(out)
    t0 = time.perf_counter()
    runs, rows, figures, costs = [], [], [], {}
    for k, job in enumerate(jobs, 1):
        try:
            run = runner.run_job(job, out, quick, root, dry=report_only, ledger=ledger,
                                 on_start=lambda log, k=k, job=job: typer.echo(
                                     f"[{k}/{len(jobs)}] {job.id}: running (log: {log})",
                                     err=True), workers=workers, scheduler=scheduler,
                                 env=job_env)
        except (KeyboardInterrupt, Terminated, runner.JobInterrupted) as exc:
            code = 143 if isinstance(exc, Terminated) or \
                getattr(exc, "returncode", 0) in (143, -signal.SIGTERM) else 130
            typer.echo(f"\nfractaliso: interrupted in job {k} of {len(jobs)} ({job.id}); the "
                       f"{k - 1} finished jobs, the finished chunks of this one and their "
                       f"compute time ({ledger.path}) are kept in {out}; run the same command "
                       "again to resume", err=True)
            raise typer.Exit(code) from None
        runs.append(run)
        if report_only and run.skipped:
            continue
        state = ("reused" if run.reused else "not computed" if run.skipped else
                 "ok" if run.ok else f"FAILED (log: {run.log})")
        typer.echo(f"[{k}/{len(jobs)}] {job.id}: {state} {run.seconds:.1f} s", err=True)
    if report_only and all(r.skipped for r in runs):
        other = "a quick run (give --quick)" if not quick else "a full-size run (leave out " \
            "--quick)"
        hint = f"; it holds the results of {other}" if any(
            not r.skipped for r in (runner.run_job(j, out, not quick, root, dry=True,
                                                   ledger=ledger) for j in jobs)) else ""
        _fail(f"--report-only: {out} holds no {'quick' if quick else 'full-size'} results of "
              f"the selected jobs{hint}; the reports there are left as they are", 2)
    for run in runs:
        job = run.job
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
    overlays = runner.overlay_figures(runs, out)
    figures += overlays
    if record:
        incomplete = [r.job.id for r in runs if r.skipped or not r.ok]
        if incomplete:
            _fail(f"not recorded: {len(incomplete)} jobs have no result "
                  f"({', '.join(incomplete)}); expectations are recorded from a complete run",
                  1)
        # before the expectations replace the rows' bands
        diff, refused = runner.record_expectations(rows, accept=accept,
                                                   jobs_run={j.id for j in jobs},
                                                   platform=here)
        for line in diff:
            typer.echo(line, err=True)
        if refused:
            _fail(f"not recorded: {len(refused)} rows changed beyond their limit (above); "
                  "check them and name them with --accept ROW (or a pattern) to record", 1)
        platforms.save_platform(here, description, runner.platforms_path())
        typer.echo(f"recorded {len(rows)} rows in {runner.EXPECTATIONS} ({len(diff)} changed) "
                   f"on platform {here}: {platforms.summary(description)}", err=True)
    if measure_spread:
        lines = runner.record_spread(rows, here)
        for line in lines:
            typer.echo(line, err=True)
        platforms.save_platform(here, description, runner.platforms_path(),
                                spread_settings=spread_settings)
        typer.echo(f"spread stored for the rows of {len(rows)} recorded on {here} "
                   f"({sum('spread ' in x for x in lines)} nonzero); the rows below are judged "
                   "with the cross-platform band", err=True)
    if quick:
        expected = json.loads(runner.EXPECTATIONS.read_text()) \
            if runner.EXPECTATIONS.exists() else {}
        runner.apply_expectations(rows, expected, None if measure_spread else here,
                                  platforms.load_platforms(runner.platforms_path()))
    else:
        evidence.apply(rows, evidence.load())
    judge_all(rows)
    previous_json = out / f"{stem}.json"
    previous = {}
    if only and previous_json.exists():
        try:
            previous = json.loads(previous_json.read_text())
        except ValueError:
            previous = {}
        rows, figures = merge(previous, rows, figures,
                              {j.id for j in jobs} | {f.job for f in overlays},
                              [j.id for j in JOBS])
        for sec, d in (previous.get("section_costs") or {}).items():
            if sec not in costs:
                costs[sec] = SectionCost(**d)
                costs[sec].this_run_s = 0.0
        costs = {s: costs[s] for s in SECTIONS if s in costs}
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
                   "(fractaliso_cli/reproduce/quick_expected.json) within the quick tolerance "
                   "(quick runs are deterministic); the paper's value is shown beside them."
                   if quick else "Each row is judged against its band: the paper's value or "
                   "an independent reference within the tolerance the method allows, or where "
                   "the tool is known to differ from the paper, a stored measurement of the "
                   "project (evidence.json); the evidence column says which.")
                + (f" Sections {', '.join(only)} were updated in this run; the other rows "
                   "are those of the previous report." if only and previous else ""))
    (out / f"{stem}.md").write_text(to_markdown(rows, figures, title=title, preamble=preamble,
                                                costs=cost_list, quick=quick))
    (out / f"{stem}.html").write_text(to_html(rows, figures, title=title, preamble=preamble,
                                              root=out, costs=cost_list, quick=quick))
    (out / f"{stem}.json").write_text(to_json(
        rows, figures, quick=quick, wall_s=wall, sections={c.section: SECTIONS[c.section]
                                                           for c in cost_list},
        section_seconds={c.section: c.this_run_s for c in cost_list},
        section_costs={c.section: asdict(c) for c in cost_list}))
    failed = [r for r in rows if r.failed]
    typer.echo(f"{summary(rows)}; wrote {out / (stem + '.md')}, {stem}.html, {stem}.json "
               f"({wall:.0f} s)")
    if failed:
        typer.echo("outside their band: " + ", ".join(r.id for r in failed), err=True)
        raise typer.Exit(1)


for _name in ("prc", "network"):
    app.command(_name, cls=_Command)(_typer_command(COMMANDS[_name]))


def _show_log() -> None:
    """What the layers below announce (e.g. a first compilation), one line each on stderr."""
    import logging

    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("fractaliso: %(message)s"))
    log = logging.getLogger("fractaliso")
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False


def main() -> None:
    import signal

    _PROCESS["own"] = True
    _show_log()
    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        app()
    except (KeyboardInterrupt, Terminated) as exc:
        typer.echo("fractaliso: interrupted", err=True)
        sys.exit(143 if isinstance(exc, Terminated) else 130)


if __name__ == "__main__":
    main()
