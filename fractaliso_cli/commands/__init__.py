"""Every command, declared once (see :mod:`.base`): the CLI and ``reproduce`` are built from
:data:`COMMANDS`."""

from __future__ import annotations

from . import cycle, ftle, network, phase, place, prc, psc, study, sweep, trajectories
from .base import Command, CommandError, Context, Interrupted, execute, load

COMMANDS: dict[str, Command] = {m.COMMAND.name: m.COMMAND for m in (
    cycle, phase, psc, place, study, sweep, ftle, trajectories, prc, network)}

__all__ = ["COMMANDS", "Command", "CommandError", "Context", "Interrupted", "execute", "load"]
