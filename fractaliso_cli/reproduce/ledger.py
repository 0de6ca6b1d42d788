"""What each job's result cost to compute, kept in ``<out>/timings.json`` beside the results.

A report built from reused results, or by a run that was interrupted and resumed, then still
states what the whole reproduction cost: a job's entry adds up the wall and CPU seconds of every
invocation that worked on it (interrupted ones included, since their finished chunks are part
of the result).  An entry is keyed on the job's config text and profile, as result reuse is, so
a changed config starts a new one.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

FILE_NAME = "timings.json"


@dataclass
class Cost:
    """Wall and CPU (user + system, of the job's process) seconds over ``invocations`` runs;
    ``finished`` once one of them completed."""

    wall_s: float = 0.0
    cpu_s: float = 0.0
    invocations: int = 0
    finished: bool = False


def fingerprint(config_text: str, profile: str | None) -> str:
    return hashlib.sha256(f"{profile or 'default'}\n{config_text}".encode()).hexdigest()[:16]


class Ledger:
    """The costs recorded in one ``--out`` folder (``timings.json``)."""

    def __init__(self, out: Path):
        self.path = Path(out) / FILE_NAME
        try:
            self._entries = json.loads(self.path.read_text())
        except (OSError, ValueError):
            self._entries = {}

    def cost(self, job_id: str, key: str) -> Cost | None:
        """The recorded cost of ``job_id`` for the config with fingerprint ``key``, if any."""
        e = self._entries.get(job_id)
        if e is None or e.get("fingerprint") != key:
            return None
        return Cost(e["wall_s"], e["cpu_s"], e["invocations"], e["finished"])

    def add(self, job_id: str, key: str, wall_s: float, cpu_s: float, finished: bool) -> Cost:
        """Add one invocation's seconds (a new fingerprint, or a job that had finished and is
        run again, starts from zero) and save."""
        old = self.cost(job_id, key)
        if old is None or old.finished:
            old = Cost()
        new = Cost(old.wall_s + wall_s, old.cpu_s + cpu_s, old.invocations + 1, finished)
        self._entries[job_id] = {"fingerprint": key, **asdict(new)}
        tmp = self.path.with_name(f".{FILE_NAME}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(self._entries, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, self.path)
        return new
