"""Rows of the reproduction report: one quantity beside its target and tolerance, judged.

A row compares one quantity with a target (the paper's value, an independent reference, or in
``--quick`` mode a stored expectation) within a tolerance: |value − target| <=
tol_abs + tol_rel |target| + n_sigma · stderr.  Rows marked ``explained`` differ from the paper
for a documented reason: they are reported, with the reason, but do not fail the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

N_SIGMA = 2.0


@dataclass
class Row:
    id: str
    section: str
    quantity: str
    value: float | None
    stderr: float | None = None
    paper: float | None = None
    reference: float | None = None
    target: float | None = None
    tol_abs: float = 0.0
    tol_rel: float = 0.0
    settings: str = ""
    note: str = ""
    explained: bool = False
    optional: bool = False  # a missing value is "n/a" (e.g. an estimator undefined here)
    verdict: str = field(default="", init=False)

    def judge(self) -> str:
        if self.value is None or (isinstance(self.value, float) and math.isnan(self.value)):
            self.verdict = "n/a" if self.optional else "missing"
        elif self.target is None:
            self.verdict = "info"
        else:
            allowed = self.tol_abs + self.tol_rel * abs(self.target)
            if self.stderr is not None and math.isfinite(self.stderr):
                allowed += N_SIGMA * self.stderr
            ok = abs(self.value - self.target) <= allowed
            self.verdict = "ok" if ok else ("explained" if self.explained else "off")
        return self.verdict

    @property
    def failed(self) -> bool:
        return self.verdict in ("off", "missing")


@dataclass
class Figure:
    section: str
    caption: str
    path: str


def settings_of(attrs: dict) -> str:
    """The integration settings of a result file, in a few words (from its root attributes)."""
    a = attrs
    parts = [f"T = {float(a['horizon']):g}" if "horizon" in a else "",
             f"rtol {float(a['rtol']):g}" if "rtol" in a and a.get("method") != "map" else "",
             "adaptive" if int(a.get("adaptive", 0)) else "",
             f"ω0 {a['omega0_source']}" if "omega0_source" in a else "",
             f"profile {a['profile']}" if a.get("profile", "default") != "default" else ""]
    return ", ".join(p for p in parts if p)
