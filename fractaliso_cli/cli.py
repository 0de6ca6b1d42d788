"""The command line: the declared commands (:mod:`fractaliso_cli.commands`) as Typer commands,
plus ``models``, ``overlay`` and ``reproduce``.

Heavy modules are imported inside the commands so that `fractaliso --help` is instant.
Exit codes: 0 success, 1 a computation failed, 2 bad input (config or options), 130 interrupted
(SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import inspect
import sys
from contextlib import contextmanager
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
EstimateOpt = Annotated[bool, typer.Option(
    "--estimate", help="compute nothing: print what the run will cost (its trajectories, the "
                       "wall time on this machine, CPU-hours, memory per worker), from the "
                       "config and a few seconds of its trajectories timed here")]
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
                  estimate: bool = False, **options) -> None:
    from .commands import Context, execute
    from .commands.base import check_options

    check_options(out, scheduler)
    cfg, text, chosen = _load(config, quick, profile, command)
    ctx = Context(config, cfg, text, chosen, out, workers=workers, scheduler=scheduler,
                  fresh=fresh, progress=progress, options=options, force=force,
                  estimate=estimate)
    with _exits():
        execute(command, ctx)


_PROCESS = {"own": False}  # True when main() runs this process (not a test's CliRunner)


@contextmanager
def _exits(fast: bool = True):
    """A CommandError ends the command with its message and code, an interrupt with its
    message and 130 or 143 (with ``fast``, skipping the interpreter's teardown when main()
    runs this process: the finished chunks are saved)."""
    from .commands import CommandError, Interrupted

    try:
        yield
    except CommandError as exc:
        _fail(exc.message, exc.code)
    except Interrupted as exc:
        typer.echo(exc.message, err=True)
        if fast and _PROCESS["own"]:
            from .execution.chunks import exit_now

            exit_now(exc.code)
        raise typer.Exit(exc.code) from None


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
    if command.estimate is not None:
        params.append(P("estimate", P.KEYWORD_ONLY, annotation=EstimateOpt, default=False))
    params += [P(o.name, P.KEYWORD_ONLY, annotation=o.annotation, default=o.default)
               for o in command.options]

    def run(**kwargs) -> None:
        _run_declared(command, **kwargs)

    run.__signature__ = inspect.Signature(params, return_annotation=None)
    run.__name__ = f"{command.name}_cmd"
    run.__doc__ = command.help
    return run


for _command in COMMANDS.values():  # every declared command, in its declared order
    app.command(_command.name, cls=_Command)(_typer_command(_command))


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


@app.command("overlay", cls=_Command)
def overlay_cmd(output: Annotated[Path, typer.Argument(help="the PNG to write")],
                results: Annotated[list[Path], typer.Argument(help="psc result files (.psc.h5)")],
                title: Annotated[str | None, typer.Option(help="figure title")] = None) -> None:
    """Draw several psc results in one figure (paper Figs. 10 and 11)."""
    from .commands.overlay import draw_overlay

    with _exits():
        curves = draw_overlay(results, output, title=title)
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
    from .commands.redraw import redraw

    with _exits():
        figures = redraw(result, output, cmap=cmap, isochrons=isochrons, closeups=closeups)
    typer.echo("wrote " + ", ".join(str(p) for p in figures))


@app.command("init", cls=_Command)
def init_cmd(kind: Annotated[str, typer.Argument(help="ode, map, psc, study or reduction")],
             path: Annotated[Path | None, typer.Argument(
                 help="the config to write (default: <kind>.toml here)")] = None,
             force: Annotated[bool, typer.Option("--force", help="overwrite an existing file")
                              ] = False) -> None:
    """Write a commented starting config that runs as written: your own ODE or map (phase),
    a phase sensitivity coefficient (psc), a study, or the phase reduction of an ODE
    (reduction: Floquet multipliers, infinitesimal PRC, phase gradient, isostables)."""
    from importlib.resources import files

    kinds = ("ode", "map", "psc", "study", "reduction")
    if kind not in kinds:
        _fail(f"argument KIND: {kind!r} is not a template; choose from {', '.join(kinds)}", 2)
    path = path or Path(f"{kind}.toml")
    if path.exists() and not force:
        _fail(f"{path} exists; give another path or --force to overwrite it", 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text((files("fractaliso_cli") / "templates" / f"{kind}.toml").read_text())
    command = {"ode": "phase", "map": "phase", "reduction": "isostable"}.get(kind, kind)
    typer.echo(f"wrote {path}; run it with: fractaliso {command} {path} --quick")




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
    from .reproduce.session import Request, reproduce

    request = Request(quick=quick, only=tuple(only) if only else None, out=out, root=root,
                      record=record, accept=tuple(accept) if accept else None,
                      measure_spread=measure_spread, report_only=report_only, workers=workers,
                      scheduler=scheduler)
    with _exits(fast=False):
        failed = reproduce(request, typer.echo)
    if failed:
        raise typer.Exit(1)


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
