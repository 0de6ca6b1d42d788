"""Provenance stamped on every result: package version, git revision, time, command line."""

from __future__ import annotations

import datetime as _dt
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

from .. import __version__


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The checkout's commit (with '-dirty' if modified), or 'unknown' outside a git checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=5).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(command: str) -> dict[str, str]:
    return {
        "fractaliso_version": __version__,
        "git_revision": git_revision(),
        "command": command,
        "argv": " ".join(sys.argv),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
