"""Checks of command-line options made before any computation: ``--out`` (a folder that can
be created and written) and ``--scheduler`` (a Dask scheduler that answers its handshake).

Each raises :class:`OptionError`, a ``typer.BadParameter``: raised inside a command it ends
the run with exit code 2 and one paragraph naming the option, without a traceback.
"""

from __future__ import annotations

import os
import socket
import tempfile
from pathlib import Path
from urllib.parse import urlparse

import typer

from ..execution.scheduler import CONNECT_TIMEOUT_S, SchedulerSilent, handshake


class OptionError(typer.BadParameter, ValueError):
    """A bad command-line option; ``option`` is its name (e.g. "--out")."""

    def __init__(self, option: str, message: str):
        self.option = option
        super().__init__(message, param_hint=f"'{option}'")


def check_out_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a folder results can be written to: an existing writable folder, or one
    that can be created (the nearest existing ancestor is a writable folder)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OptionError(option, f"{p} is a file; give a folder for the result files (it is "
                          "created if missing)")
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OptionError(option, f"{p} cannot be created: {probe} is a file; give a folder "
                          "for the result files")
    if probe.exists() and not _writable(probe):
        raise OptionError(option, f"{p} is not writable ({probe} is read-only for this user); "
                          "give a folder you can write to")
    return p


def _writable(folder: Path) -> bool:
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:  # a read-only file system passes os.access for root
        fd, name = tempfile.mkstemp(prefix=".fractaliso-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(name)
    return True


def scheduler_address(address: str, option: str = "--scheduler") -> tuple[str, int]:
    """(host, port) of a Dask scheduler address such as tcp://10.0.0.5:8786 or host:8786."""
    text = address.strip()
    parsed = urlparse(text if "://" in text else f"tcp://{text}")
    if parsed.scheme not in ("tcp", "tls", "ws", "wss") or not parsed.hostname:
        raise OptionError(option, f"{address!r} is not a scheduler address; give "
                          "tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786)")
    try:
        port = parsed.port or 8786
    except ValueError:
        raise OptionError(option, f"{address!r} has an invalid port; give "
                          "tcp://HOST:PORT with PORT from 1 to 65535") from None
    return parsed.hostname, port


def check_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S,
                    option: str = "--scheduler") -> str:
    """Refuse a scheduler that does not accept a connection, or accepts one and sends no
    Dask handshake, within ``timeout`` seconds each (the Dask client itself would wait much
    longer, then raise a traceback).  ``option`` names the setting in the message."""
    host, port = scheduler_address(address, option)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise OptionError(option, f"no Dask scheduler reachable at {address} ({why} "
                          f"within {timeout:g} s); start one with `dask scheduler` or give "
                          "the address it prints (tcp://HOST:PORT)") from None
    try:
        handshake(address.strip(), timeout)
    except OSError as exc:
        silent = isinstance(exc, SchedulerSilent)
        why = (f"it accepts connections but sent no Dask handshake within {timeout:g} s"
               if silent else f"its Dask handshake failed ({exc})")
        raise OptionError(option, f"no Dask scheduler answers at {address}: {why}; the "
                          "scheduler there is stopped or overloaded, or another service "
                          "listens on that port; give the address of a running scheduler "
                          "(tcp://HOST:PORT, as `dask scheduler` prints it)") from None
    return address
