"""What each command computes, as plain dataclasses of arrays: below experiments (which build
them), io (which writes and reads them) and plots (which draw them).

Array shapes are given on each field; ``n`` is a number of points, ``m`` of ε values.  Names
are loaded on first use, so that ``results.rows`` stays cheap to import.
"""

from __future__ import annotations

import importlib

_WHERE = {"ConvergenceCheck": "check", "FtleResult": "ftle", "TrajectoriesResult": "ftle",
          "IsostableResult": "isostable", "MemberResult": "network",
          "NetworkResult": "network", "PhaseResult": "phase", "PlacementResult": "placement",
          "PrcCurve": "prc", "PrcResult": "prc", "PscResult": "psc", "StudyLevel": "study",
          "StudyResult": "study", "SweepResult": "sweep"}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
