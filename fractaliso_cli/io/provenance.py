"""Provenance stamped on every result: package version, the project's git revision, the
fingerprint of the code that computed it, the Python/numpy/numba versions, platform and core
count, time, command line."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

from .. import __version__
from ..fingerprint import code_fingerprint, library_version

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # fractaliso_cli/
PROJECT = "fractaliso"
# Written at install time by a packaging step (one line: the revision), if there is one.
INSTALLED_REVISION = PACKAGE_DIR / "_revision.txt"


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                          timeout=5, check=True).stdout.strip()


def _is_this_project(toplevel: Path, package_dir: Path) -> bool:
    """The repository holds this package: its pyproject names the project "fractaliso" and
    the package folder lies inside it (not a non-editable install inside another repo)."""
    try:
        text = (toplevel / "pyproject.toml").read_text()
    except OSError:
        return False
    named = any(line.split("=", 1)[1].strip().strip("\"'") == PROJECT
                for line in text.splitlines()
                if line.split("=", 1)[0].strip() == "name" and "=" in line)
    try:
        inside = package_dir.resolve().relative_to(toplevel.resolve()) == Path(package_dir.name)
    except ValueError:
        inside = False
    return named and inside


def revision_of(package_dir: Path) -> str:
    """The commit of the checkout holding ``package_dir`` (with '-dirty' if modified) when
    that checkout is this project's; else the revision recorded at install time; else
    'unknown'."""
    try:
        toplevel = Path(_git(package_dir, "rev-parse", "--show-toplevel"))
        if _is_this_project(toplevel, package_dir):
            rev = _git(toplevel, "rev-parse", "HEAD")
            dirty = _git(toplevel, "status", "--porcelain", "--untracked-files=no")
            return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        recorded = (package_dir / INSTALLED_REVISION.name).read_text().strip()
        if recorded:
            return recorded
    except OSError:
        pass
    return "unknown"


@lru_cache(maxsize=1)
def git_revision() -> str:
    return revision_of(PACKAGE_DIR)


@lru_cache(maxsize=1)
def environment() -> dict[str, str]:
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (macOS)
        cores = os.cpu_count() or 1
    return {"python_version": platform.python_version(), "numpy_version": library_version("numpy"),
            "numba_version": library_version("numba"), "platform": platform.platform(),
            "cpu_count": str(cores)}


def provenance(command: str) -> dict[str, str]:
    return {
        "fractaliso_version": __version__,
        "git_revision": git_revision(),
        "code_fingerprint": code_fingerprint(),
        **environment(),
        "command": command,
        "argv": " ".join(sys.argv),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
