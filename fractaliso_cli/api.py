"""The Python API: every command as a function returning an ``xarray.Dataset``.

    import fractaliso_cli as fi
    ds = fi.phase("configs/vdp.toml", profile="quick", grid={"axes": {"x": {"num": 20}}})
    ds.phase.plot()

``config`` is a path (TOML or YAML), a dict with the same structure, or a validated
:class:`~fractaliso_cli.config.Config`; keyword ``overrides`` are tables merged over it by the
profiles' rule (a table merges key by key, anything else replaces).  The command runs exactly
as on the command line (the same :func:`fractaliso_cli.commands.execute`): its result file and
figures go to ``out`` (default: a temporary folder, removed afterwards), it is checkpointed
and resumable there, an up-to-date result there is reused (``force=True`` recomputes), and
the Dataset is that file read back by :func:`open_result`.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from .commands import COMMANDS
from .io.dataset import open_result


def _config_file(name: str, config, profile: str | None, overrides: dict, folder: Path,
                 network: bool) -> tuple[Path, Path, str, str | None]:
    """(file to load, the config's own path, how errors name it, profile to load it with):
    the config file as given, or the config with its profile applied and the overrides merged
    over that, written as YAML to ``folder`` (so that the overrides win over the profile)."""
    import yaml

    from .config import Config, apply_profiles, deep_merge, read_config_text

    if isinstance(config, (str, Path)) and not overrides:
        return Path(config), Path(config), str(config), profile
    passed = f"fractaliso_cli.{name}(...)"
    if isinstance(config, (str, Path)):
        raw, own = read_config_text(config)[1], Path(config)
        shown = f"{config} with the overrides passed to {passed}"
    elif isinstance(config, (Config, dict)):
        raw = json.loads(config.model_dump_json(exclude_unset=True)) \
            if isinstance(config, Config) else config
        own, shown = None, f"the config passed to {passed}"
    else:
        raise TypeError("config: give a path, a dict or a fractaliso_cli.config.Config, not "
                        f"{type(config).__name__}")
    keyed = None
    if network:
        from .config.network import _raw_label

        keyed = {"members": _raw_label}
    merged = deep_merge(apply_profiles(raw, profile, shown, keyed), overrides, keyed)
    merged.pop("profiles", None)
    path = folder / f".{merged.get('name', 'config')}.api.yaml"
    path.write_text(yaml.safe_dump(merged, sort_keys=False))
    return path, own or path, shown, None


def run_command(name: str, config, *, profile: str | None = None, out=None,
                workers: int | None = None, scheduler: str | None = None,
                fresh: bool = False, progress: bool = True, force: bool = False,
                **overrides):
    """Run the command ``name`` on ``config``; its result as an ``xarray.Dataset``."""
    from .commands import Context, execute, load
    from .commands.base import QUIET, check_options
    from .config import ConfigError

    command = COMMANDS[name]
    with tempfile.TemporaryDirectory(prefix="fractaliso-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        check_options(folder, scheduler)
        folder.mkdir(parents=True, exist_ok=True)
        path, own, shown, load_profile = _config_file(name, config, profile, overrides,
                                                      folder, command.loader == "network")
        try:
            cfg, text = load(command, path, load_profile)
        except ConfigError as exc:
            raise exc.located(shown) from None
        ctx = Context(own, cfg, text, profile, folder, workers=workers, scheduler=scheduler,
                      fresh=fresh, progress=progress, force=force, shown=shown)
        token = QUIET.set(True)
        try:
            execute(command, ctx)
        finally:
            QUIET.reset(token)
        ds = open_result(ctx.out_path(command.suffix))
        return ds.load()


def _command_function(name: str):
    def run(config, *, profile: str | None = None, out=None, workers: int | None = None,
            scheduler: str | None = None, fresh: bool = False, progress: bool = True,
            force: bool = False, **overrides):
        return run_command(name, config, profile=profile, out=out, workers=workers,
                           scheduler=scheduler, fresh=fresh, progress=progress, force=force,
                           **overrides)

    run.__name__ = run.__qualname__ = name
    run.__doc__ = (COMMANDS[name].help.split("\n\n")[0] + "\n\nReturns the result as an "
                   "xarray.Dataset; see :mod:`fractaliso_cli.api` for the arguments.")
    return run


for _name in COMMANDS:  # every declared command, as a function of the same name
    globals()[_name] = _command_function(_name)

__all__ = sorted([*COMMANDS, "open_result"])
