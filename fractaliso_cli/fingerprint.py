"""The fingerprint of the code that computes results: what a reused result or a resumed
checkpoint must have been made by."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent  # fractaliso_cli/
# The libraries whose code decides the numbers, beside the package's own source.
NUMERIC_LIBRARIES = ("numpy", "scipy", "numba", "llvmlite")


def library_version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Sixteen hex digits over every Python source file of the package (path and bytes: the
    models, the kernel template and its generators, the tableaus, the analysis) and the
    versions of the numerical libraries.  Two results with the same resolved config and the
    same fingerprint were computed by the same code, committed or not; the git revision is
    provenance only (an installed copy may have none)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    for lib in NUMERIC_LIBRARIES:
        h.update(f"{lib}={library_version(lib)}\0".encode())
    return h.hexdigest()[:16]
