"""What every command is: a declaration (:class:`Command`) and the one path all of them take,
config → validate → run (checkpointed) → write → draw → summarise (:func:`execute`).

The Typer commands (``cli.py``) and ``fractaliso reproduce`` are built from the declarations in
:data:`fractaliso_cli.commands.COMMANDS`; adding a command is one new module here.
"""

from __future__ import annotations

from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class CommandError(Exception):
    """A clean exit: ``message`` for the user, ``code`` 1 (a computation failed) or 2 (bad
    input)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.message, self.code = message, code


class RunRefused(CommandError):
    """Bad input found while computing (e.g. a set A entirely outside the basin): exit 2, and
    what the run wrote is removed."""

    def __init__(self, message: str):
        super().__init__(message, 2)


class Interrupted(Exception):
    """The run was stopped by SIGINT (``code`` 130) or SIGTERM (143); finished chunks are
    kept."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.message, self.code = message, code


@dataclass
class Context:
    """One invocation: the config as loaded, where results go, and how to execute."""

    config_path: Path
    cfg: Any  # a validated Config (a NetworkRun for `network`)
    text: str  # the config file as read
    profile: str | None
    out: Path
    workers: int | None = None
    scheduler: str | None = None
    fresh: bool = False
    progress: bool = True
    options: dict = field(default_factory=dict)  # the command's own options (e.g. --compare)
    force: bool = False  # recompute even if an up-to-date result is there
    stem: str | None = None  # the files' name (default: the config's name)
    redirect: dict = field(default_factory=dict)  # suffix → path (`plot -o`)
    shown: str | None = None  # how errors name the config (default: config_path)
    estimate: bool = False  # print the run's cost instead of running it (`--estimate`)

    @property
    def where(self) -> str:
        return self.shown or str(self.config_path)

    @property
    def name(self) -> str:
        return self.stem or self.cfg.name

    def out_path(self, suffix: str) -> Path:
        if suffix in self.redirect:
            return self.redirect[suffix]
        self.out.mkdir(parents=True, exist_ok=True)
        return self.out / f"{self.name}{suffix}"

    def provenance(self) -> dict:
        """The keyword arguments every io writer takes: the config as run and resolved."""
        return {"config_text": self.text, "config_json": self.config_json(),
                "profile": self.profile}

    def config_json(self) -> str:
        from ..config import resolved_json

        return resolved_json(self.cfg)

    def run_options(self) -> dict:
        """The keyword arguments of every experiment's ``run``: execution choices."""
        return {"workers": self.workers, "scheduler": self.scheduler, "fresh": self.fresh,
                "progress": self.progress}


@dataclass(frozen=True)
class Option:
    """A command's own command-line option: ``name`` (the parameter), its Typer annotation
    and default."""

    name: str
    annotation: Any
    default: Any = None


@dataclass(frozen=True)
class Command:
    """One command, declared once.

    ``requires(cfg)`` names what the config lacks (a message) or None; ``run(ctx, path)``
    computes the result (``path``: where it will be written, so that chunks are checkpointed
    beside it); ``write(path, res, ctx)`` writes it; ``draw(res, ctx)`` writes its figures and
    returns their paths; ``show(res, ctx)`` prints the summary; ``rows(job, result, attrs,
    section)`` gives the report rows of a result file for ``fractaliso reproduce``.
    ``batch``: it integrates batches of trajectories (takes --workers, --scheduler, --fresh,
    --progress, and its result is checkpointed and resumable).  ``keeps(path, ctx)``: the
    folders where a run keeps finished work beside ``path`` (default: its checkpoint folder),
    each dropped once the result is written (which then holds their chunks) except those
    ``lasting(path, ctx)`` names (a study's level store); ``extras(res, ctx)``: files written
    beside the result and figures (their paths);
    ``order``: its place in listings (``--help``); ``estimate(ctx)``: the run's cost, a
    :class:`~fractaliso_cli.experiments.estimate.CostEstimate` (offered as ``--estimate``).
    """

    name: str
    help: str
    suffix: str
    run: Callable
    write: Callable
    show: Callable
    draw: Callable | None = None
    requires: Callable | None = None
    rows: Callable | None = None
    batch: bool = True
    options: tuple[Option, ...] = ()
    loader: str = "config"  # "config" (load_config) or "network" (load_network)
    figures: tuple[str, ...] = ()  # suffixes of the files ``draw`` writes
    read: Callable | None = None  # (path, ctx) → the result of a file, for redrawing
    resolved: Callable | None = None  # ctx → the resolved config stored (default: the config's)
    keeps: Callable | None = None
    lasting: Callable | None = None
    extras: Callable | None = None
    estimate: Callable | None = None
    order: int = 100

    def kept_folders(self, path: Path, ctx: Context) -> list[Path]:
        from ..execution.checkpoint import checkpoint_folder

        return self.keeps(path, ctx) if self.keeps is not None else [checkpoint_folder(path)]


def check_options(out: Path, scheduler: str | None) -> None:
    """``--out`` and ``--scheduler`` checked before the config is loaded or anything computed
    (OptionError, exit 2): a scheduler that accepts connections but sends no Dask handshake
    would leave the Dask client waiting for ever."""
    from ..config.options import check_out_dir, check_scheduler

    check_out_dir(out)
    if scheduler is not None:
        check_scheduler(scheduler, timeout=5)


def load(command: Command, config: Path, profile: str | None):
    """(cfg, text) of ``config`` under ``profile``; ConfigError on bad input."""
    if command.loader == "network":
        from ..config.network import load_network

        return load_network(config, profile)
    from ..config import load_config

    return load_config(config, profile)


def execute(command: Command, ctx: Context) -> Any:
    """Run ``command`` on ``ctx``: the one skeleton of every command (its options checked
    first by :func:`check_options`).  Raises CommandError for a clean exit with a message,
    Interrupted on SIGINT/SIGTERM."""
    if command.requires is not None:
        missing = command.requires(ctx.cfg)
        if missing:
            raise CommandError(f"config error in {ctx.where}: {missing}", 2)
    if ctx.estimate:
        cost = _guarded(lambda: command.estimate(ctx), ctx)
        for line in cost.lines():
            _echo(line)
        return cost
    out_existed = ctx.out.exists()
    path = ctx.out_path(command.suffix)
    if not (ctx.force or ctx.fresh or any(v is not None for v in ctx.options.values())) \
            and up_to_date(command, ctx, path):
        from ..fingerprint import code_fingerprint

        _echo(f"up to date: {path} (the same resolved config, computed by the same code: "
              f"fingerprint {code_fingerprint()}; --force recomputes)")
        return None
    before = _present(command, ctx, path) | ({ctx.out} if out_existed else set())
    try:
        if command.batch:
            res = _checkpointed(command, ctx, path)
        else:
            res = _guarded(lambda: command.run(ctx, path), ctx)
            command.write(path, res, ctx)
    except RunRefused:
        _remove_new(command, ctx, path, before)
        raise
    figures = command.draw(res, ctx) if command.draw is not None else []
    extras = command.extras(res, ctx) if command.extras is not None else []
    command.show(res, ctx)
    _echo("wrote " + _join([path, *figures, *extras]))
    return res


def _outputs(command: Command, ctx: Context, path: Path) -> list[Path]:
    """Everything a run may write beside ``path``: the result, its lock, the folders of
    finished work and the figures."""
    from ..execution.checkpoint import lock_path

    return [path, lock_path(path), *command.kept_folders(path, ctx),
            *(ctx.out_path(s) for s in command.figures)]


def _present(command: Command, ctx: Context, path: Path) -> set[Path]:
    """What of a run's outputs exists before it starts (so that a refused run removes only
    what it wrote)."""
    return {p for p in _outputs(command, ctx, path) if p.exists()}


def _remove_new(command: Command, ctx: Context, path: Path, before: set[Path]) -> None:
    import shutil

    for p in _outputs(command, ctx, path):
        if p in before or not p.exists():
            continue
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
    if ctx.out not in before and ctx.out.is_dir() and not any(ctx.out.iterdir()):
        ctx.out.rmdir()


def up_to_date(command: Command, ctx: Context, path: Path) -> bool:
    """Whether ``path`` holds this run's result already: the same resolved config and code
    fingerprint (the package's source and the numerical libraries' versions: an uncommitted
    edit of a model counts), with every figure there (a command that can read its result back
    redraws missing figures).  The config text and profile recorded in it are brought up to
    date (a comment edited in the config changes no number)."""
    if not path.exists():
        return False
    figures_there = all(ctx.out_path(s).exists() for s in command.figures)
    if not figures_there and command.read is None:
        return False
    from ..io.hdf5 import read_attrs, update_attrs
    from ..io.provenance import provenance

    resolved = command.resolved(ctx) if command.resolved else ctx.config_json()
    try:
        a = read_attrs(path)
    except OSError:
        return False
    same = (a.get("config_resolved") == resolved
            and a.get("code_fingerprint") == provenance(command.name)["code_fingerprint"])
    profile = ctx.profile or "default"
    if same and (a.get("config") != ctx.text or a.get("profile") != profile):
        update_attrs(path, {"config": ctx.text, "profile": profile})
    if same and not figures_there:
        command.draw(command.read(path, ctx), ctx)
    return same


def _join(paths) -> str:
    names = [str(p) for p in paths]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


QUIET: ContextVar[bool] = ContextVar("quiet", default=False)
"""True while the Python API runs a command: its summary is not printed."""


def _echo(text: str, err: bool = False, nl: bool = True) -> None:
    if QUIET.get():
        return
    import typer

    typer.echo(text, err=err, nl=nl)


def _guarded(compute: Callable, ctx: Context):
    """``compute()`` with the errors a computation may end in turned into clean exits."""
    from ..analysis.cycle import CycleNotFound
    from ..config import ConfigError
    from ..execution.checkpoint import (
        CheckpointLocked,
        CheckpointMismatch,
        CheckpointOfOtherCode,
    )

    try:
        return compute()
    except CycleNotFound as exc:
        raise CommandError(f"no cycle found: {exc}", 1) from None
    except (CheckpointLocked, CheckpointOfOtherCode) as exc:
        raise CommandError(str(exc), 2) from None
    except CheckpointMismatch as exc:
        raise CommandError(f"config error in {ctx.where}: {exc}", 2) from None
    except ConnectionError as exc:  # a Dask scheduler that stopped answering during the run
        raise CommandError(f"lost the Dask scheduler: {exc}; the finished chunks are kept: "
                           "run the same command again to resume", 1) from None
    except ConfigError as exc:
        raise RunRefused(str(exc.located(ctx.where))) from None


def _checkpointed(command: Command, ctx: Context, path: Path):
    """Compute with finished chunks checkpointed beside ``path``; write the result, which then
    holds the chunks, so the kept folders are dropped (all but the lasting ones).
    Interruptions keep the chunks."""
    import shutil

    from .signals import Terminated

    try:
        res = _guarded(lambda: command.run(ctx, path), ctx)
    except (KeyboardInterrupt, Terminated) as exc:
        kept = command.kept_folders(path, ctx)
        folders = [f for f in kept if f.exists()] or kept[:1]
        saved = sum(1 for f in folders for p in f.rglob("*.npz") if not p.name.startswith("."))
        folder = ", ".join(str(f) for f in folders)
        raise Interrupted(f"\nfractaliso: interrupted; {saved} finished chunks are kept in "
                          f"{folder}; run the same command again to resume",
                          143 if isinstance(exc, Terminated) else 130) from None
    command.write(path, res, ctx)
    lasting = command.lasting(path, ctx) if command.lasting is not None else []
    for folder in command.kept_folders(path, ctx):
        if folder not in lasting:
            shutil.rmtree(folder, ignore_errors=True)
    return res


def figure(ctx: Context, suffix: str, fig) -> list[Path]:
    """Write ``fig`` as ``<name><suffix>`` at the config's dpi; [its path] for the summary."""
    from ..plots.figure import save

    png = ctx.out_path(suffix)
    save(fig, png, dpi=ctx.cfg.plot.dpi)
    return [png]


def report_check(check) -> None:
    """Print a convergence check's summary and, if it failed, what to do."""
    if check is None:
        return
    _echo(check.summary(), err=not check.passed)
    if not check.passed:
        _echo("warning: phases are not converged at these settings; tighten rtol or "
              "lengthen the horizon (or see --profile)", err=True)
