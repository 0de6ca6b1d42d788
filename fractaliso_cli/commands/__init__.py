"""Every command, declared once (see :mod:`.base`): each module of this package that defines
``COMMAND`` is a command.  The CLI, ``fractaliso reproduce``, the Python API
(:mod:`fractaliso_cli.api`) and ``fractaliso_cli``'s attributes are all built from
:data:`COMMANDS`, so a new command is one new module here and nothing else."""

from __future__ import annotations

import importlib
import pkgutil

from .base import Command, CommandError, Context, Interrupted, execute, load


def _declared() -> dict[str, Command]:
    """The ``COMMAND`` of every module of this package, in their declared ``order``."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        command = getattr(module, "COMMAND", None)
        if isinstance(command, Command):
            found.append(command)
    return {c.name: c for c in sorted(found, key=lambda c: (c.order, c.name))}


COMMANDS: dict[str, Command] = _declared()

__all__ = ["COMMANDS", "Command", "CommandError", "Context", "Interrupted", "execute", "load"]
