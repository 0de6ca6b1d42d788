"""Redrawing a result file without computing (`fractaliso plot`): the command named in the
file, its stored config and profile, then that command's ``read`` and ``draw``."""

from __future__ import annotations

import tempfile
from pathlib import Path

from .base import Command, CommandError, Context, load


def redraw(result: Path, output: Path | None = None, *, cmap: str | None = None,
           isochrons: int | None = None, closeups: bool | None = None) -> list[Path]:
    """Draw the figures of ``result`` again (the main one at ``output`` when given, the others
    beside it); their paths.  ``cmap``, ``isochrons`` and ``closeups`` (mark the config's
    close-up regions or not) replace the stored config's plot settings.  CommandError (exit 2)
    for a file that is not a fractaliso result."""
    from . import COMMANDS

    result = Path(result)
    name, attrs = _command_of(result)
    command = COMMANDS.get(name)
    if command is None or command.read is None or command.draw is None:
        raise CommandError(f"{result} is a result of {name!r}, which has no figure to redraw",
                           2)
    if cmap is not None:
        _check_cmap(cmap)
    profile = str(attrs.get("profile", "default"))
    cfg, text = stored_config(result, command, str(attrs.get("config", "")),
                              None if profile == "default" else profile)
    cfg = _with_plot(cfg, cmap=cmap, isochrons=isochrons, closeups=closeups)
    main = next((s for s in command.figures if s.endswith(".png")), command.figures[0])
    stem = result.name.removesuffix(command.suffix) if result.name.endswith(command.suffix) \
        else result.stem
    if output is not None:
        output.parent.mkdir(parents=True, exist_ok=True)
    ctx = Context(result, cfg, text, None if profile == "default" else profile,
                  output.parent if output is not None else result.parent, progress=False,
                  stem=stem, redirect={main: output} if output is not None else {})
    return command.draw(command.read(result, ctx), ctx)


def _command_of(result: Path) -> tuple[str, dict]:
    """The command that wrote ``result`` and the file's root attributes."""
    from ..io.hdf5 import read_attrs

    if not result.is_file():
        raise CommandError(f"argument RESULT: no file {result}", 2)
    try:
        attrs = read_attrs(result)
    except OSError:
        raise CommandError(f"{result} is not a fractaliso result file (not an HDF5 file); "
                           "give a .h5 file written by a fractaliso command", 2) from None
    name = attrs.get("command")
    if not name or "config" not in attrs:
        raise CommandError(f"{result} is not a fractaliso result file (an HDF5 file without "
                           "the command and config attributes every result carries); give a "
                           ".h5 file written by a fractaliso command", 2)
    return str(name), attrs


def stored_config(result: Path, command: Command, text: str, profile: str | None):
    """(cfg, text) of the config stored in ``result``, loaded as the command loads a config
    file (TOML, else YAML); CommandError (exit 2) when it no longer validates."""
    import tomllib

    from ..config import ConfigError

    try:
        tomllib.loads(text)
        suffix = ".toml"
    except tomllib.TOMLDecodeError:
        suffix = ".yaml"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"stored{suffix}"
        path.write_text(text)
        try:
            return load(command, path, profile)
        except ConfigError as exc:
            message = exc.message.replace(str(path), f"the config stored in {result}")
            raise CommandError(f"the config stored in {result} no longer validates: field "
                               f"'{exc.field}': {message}", 2) from None


def _check_cmap(cmap: str) -> None:
    import matplotlib

    if cmap not in matplotlib.colormaps:
        raise CommandError(f"option --cmap: {cmap!r} is not a matplotlib colour map (e.g. hsv, "
                           "twilight)", 2)


def _with_plot(cfg, **changes):
    """``cfg`` with its plot settings changed where a value is given."""
    import dataclasses

    update = {k: v for k, v in changes.items() if v is not None}
    if update.get("closeups") is True:
        update.pop("closeups")  # the config's regions, as stored
    elif update.get("closeups") is False:
        update["closeups"] = []
    if not update:
        return cfg
    plot = cfg.plot.model_copy(update=update)
    if dataclasses.is_dataclass(cfg):  # a network run
        return dataclasses.replace(cfg, plot=plot)
    return cfg.model_copy(update={"plot": plot})
