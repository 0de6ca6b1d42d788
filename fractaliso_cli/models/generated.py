"""Generated modules: Python source written to a cache folder and imported from there.

Both kinds of generated code go through :func:`load_generated`: the kernel modules of
:mod:`fractaliso_cli.integrate.codegen` and the modules compiled from user-defined models
(:mod:`fractaliso_cli.models.user`).  A module's name is a hash of everything its text depends
on, so one rule serves both: the file is written only when absent (atomically, so a reader never
sees half a file, and its modification time, which numba's cache index checks, stays put), then
imported by file location and registered in ``sys.modules`` under that name.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

_LOCK = threading.RLock()
LOG = logging.getLogger("fractaliso")


def cache_dir() -> Path:
    """Folder for generated modules: $FRACTALISO_CACHE_DIR or ~/.cache/fractaliso, /kernels."""
    root = os.environ.get("FRACTALISO_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "fractaliso"
    )
    path = Path(root) / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


def generated_path(mod_name: str) -> Path:
    """Where the generated module ``mod_name`` is (or will be) written."""
    return cache_dir() / f"{mod_name}.py"


def compiled_before(mod_name: str) -> bool:
    """Whether numba's on-disk cache holds compiled functions of ``mod_name``."""
    return any((cache_dir() / "__pycache__").glob(f"{mod_name}.*.nbi"))


def load_generated(mod_name: str, make_source: Callable[[], str],
                   label: str | None = None) -> ModuleType:
    """Import the generated module ``mod_name``, writing ``make_source()`` first if absent.

    ``make_source`` is called only when the file is missing, so a warm start does not
    regenerate the text.  A module that fails to execute is not left in ``sys.modules``.
    With ``label``, a module that numba has not compiled before is announced on the
    ``fractaliso`` logger (its first use compiles it, which takes up to a minute).
    """
    with _LOCK:
        module = sys.modules.get(mod_name)
        if module is not None:
            return module
        path = generated_path(mod_name)
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(make_source())
            os.replace(tmp, path)
        if label is not None and not compiled_before(mod_name):
            LOG.info("compiling the kernels of %s for the first time (up to a minute per "
                     "kernel family; cached afterwards)", label)
        spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[mod_name]
            raise
        return module
