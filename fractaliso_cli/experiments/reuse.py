"""Phases of a sample-size study taken from a psc result of the same problem (``study.reuse``).

A psc run on the set A at the study's settings has integrated every point of the study's
finest grid already when its ``psc.segment.num`` equals the largest size: the study's grid is
``linspace(start, stop, sizes[-1])``, the psc grid ``linspace(start, stop, num)``.  The file
is used only when everything that determines a phase is the same (the model, the phase table,
ω0 as used, ε, the direction and the set A), and each level only when the file holds all of its
points (coordinates equal to the last bit); otherwise the study integrates them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import Config, resolved_json

# What determines the phases of the points of A and their neighbours, as paths into the
# resolved config; the set A is compared with the segment the psc run used.
COMPARED = ("model", "phase", "psc.direction", "psc.epsilon")
SEGMENT_FIELDS = ("variable", "start", "stop", "fixed")


@dataclass(frozen=True)
class StoredPhases:
    """The phases of a psc result: ``coord`` (n,), ``center`` (n,), ``minus``/``plus``
    (n, m), read from ``path``."""

    path: Path
    coord: np.ndarray
    center: np.ndarray
    minus: np.ndarray
    plus: np.ndarray

    def rows_of(self, coord: np.ndarray) -> np.ndarray | None:
        """Indices of ``coord`` in the stored coordinates (exact matches), or None when any
        point is missing."""
        order = np.argsort(self.coord, kind="stable")
        pos = np.clip(np.searchsorted(self.coord[order], coord), 0, len(order) - 1)
        rows = order[pos]
        return rows if np.array_equal(self.coord[rows], coord) else None

    def take(self, rows: np.ndarray):
        """(center (k,), minus (k, m), plus (k, m)) of the stored points ``rows``."""
        return self.center[rows], self.minus[rows], self.plus[rows]


def reuse_path(cfg: Config, out: Path | None, base: Path | None) -> tuple[Path | None, list]:
    """Where ``study.reuse`` is: a relative path is looked for in the output folder ``out``
    first, then beside the config (``base``); (the path or None, the places looked in)."""
    given = Path(cfg.study.reuse)
    if given.is_absolute():
        places = [given]
    else:
        places = [p / given for p in (out, base) if p is not None] or [given]
    return next((p for p in places if p.exists()), None), places


def _at(table: dict, dotted: str):
    for key in dotted.split("."):
        table = table.get(key) if isinstance(table, dict) else None
    return table


def first_difference(there, here, prefix: str) -> str | None:
    """The dotted name of the first field where two resolved tables differ, or None."""
    if isinstance(there, dict) and isinstance(here, dict):
        for key in sorted(set(there) | set(here)):
            found = first_difference(there.get(key), here.get(key), f"{prefix}.{key}")
            if found:
                return found
        return None
    return None if there == here else prefix


def mismatch(stored: dict, cfg: Config, omega0: float, source: str) -> str | None:
    """Why the phases of a psc result (:func:`~..io.results.read_psc_phases`) are not the
    study's: the code that computed them, or the first field that differs, with both values;
    None when they match."""
    import json

    from ..fingerprint import code_fingerprint

    if stored.get("code_fingerprint") != code_fingerprint():
        return (f"computed by other code (fingerprint {stored.get('code_fingerprint')} there, "
                f"{code_fingerprint()} here)")
    here = json.loads(resolved_json(cfg))
    there = stored["resolved"]
    for field in COMPARED:
        found = first_difference(_at(there, field), _at(here, field), field)
        if found:
            return f"{found} differs ({_at(there, found)!r} there, {_at(here, found)!r} here)"
    for key in SEGMENT_FIELDS:
        a, b = stored["segment"].get(key), here["psc"]["segment"].get(key)
        if a != b:
            return f"psc.segment.{key} differs ({a!r} there, {b!r} here)"
    if stored["omega0_source"] != source or stored["omega0"] != omega0:
        return (f"omega0 differs ({stored['omega0']!r} ({stored['omega0_source']}) there, "
                f"{omega0!r} ({source}) here)")
    if not np.array_equal(stored["epsilon"], np.asarray(cfg.psc.epsilons, dtype=float)):
        return "psc.epsilon differs (the stored values)"
    return None


def load(cfg: Config, omega0: float, source: str, out: Path | None, base: Path | None
         ) -> tuple[StoredPhases | None, str | None]:
    """The phases ``study.reuse`` names when they are this study's, else None with one line
    saying why (None, None when the config names no file)."""
    if not cfg.study.reuse:
        return None, None
    path, places = reuse_path(cfg, out, base)
    if path is None:
        return None, (f"study.reuse: {Path(cfg.study.reuse).name} not found (looked in "
                      f"{', '.join(str(p) for p in places)}): computing the phases")
    from ..io.results import read_psc_phases

    try:
        stored = read_psc_phases(path)
    except (OSError, KeyError, ValueError) as exc:
        return None, f"study.reuse: {path} is not a readable psc result ({exc}): computing " \
                     "the phases"
    why = mismatch(stored, cfg, omega0, source)
    if why:
        return None, f"study.reuse: not reusing {path}: {why}; computing the phases"
    return StoredPhases(path, stored["coord"], stored["center"], stored["minus"],
                        stored["plus"]), None
