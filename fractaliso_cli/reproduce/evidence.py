"""Stored full-size measurements of the project (``evidence.json``, keyed by report row id) and
the bands they give.

An entry records what a command produced at a revision: value, error, config, profile,
revision, date, the command, where it is written up, and why it differs from the paper.  It sets
the band of a full-size row whose number is known to differ from the paper's; the row then
still fails if the tool's number leaves that band.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..results.rows import N_SIGMA, Row

EVIDENCE = Path(__file__).with_name("evidence.json")


def load(path: Path = EVIDENCE) -> dict:
    data = json.loads(path.read_text())
    return {k: v for k, v in data.items() if not k.startswith("_")}


def describe(key: str, e: dict) -> str:
    err = f" ± {e['error']:g}" if e.get("error") is not None else ""
    return (f"evidence.json[{key}]: {e['quantity']} = {e['value']:g}{err} ({e['config']}, "
            f"profile {e['profile']}, revision {e['revision']}, {e['date']}; {e['command']})")


def apply(rows: list[Row], evidence: dict) -> None:
    """Full size: rows with a stored measurement take their band from it; a band that excludes
    the paper's value says so in the note (numbers from the row and the entry)."""
    for r in rows:
        e = evidence.get(r.id)
        if e is None:
            continue
        own = r.stderr if r.stderr is not None and math.isfinite(r.stderr) else 0.0
        err = math.hypot(e["error"] or 0.0, own)
        r.band = (e["value"] - N_SIGMA * err, e["value"] + N_SIGMA * err)
        r.evidence = describe(r.id, e)
        if r.differs_from_paper():
            r.note = (f"differs from the paper: {r.paper:g} vs {r.value:.4g}; band from "
                      f"evidence.json[{r.id}] ({e['why']})" + (f"; {r.note}" if r.note else ""))
