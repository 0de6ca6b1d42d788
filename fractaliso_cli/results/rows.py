"""Rows of the reproduction report: one quantity with the band its method allows, judged.

A *quantity* row has a value (with its error where the method gives one) and a ``band``
[lo, hi] with the ``evidence`` it comes from: the paper's value widened by the tolerance the
method allows (a fixed tolerance plus ``N_SIGMA`` standard errors), an independent reference
within its digits, a stored measurement of the project (``reproduce/evidence.json``: value,
error, config, profile, revision), or in ``--quick`` mode the stored expectation within the
quick tolerance.  Inside the band: ``ok``; outside: ``failed``, whatever the note says.  A band
that excludes the paper's value says so in the note ("differs from the paper: ...").

A *figure* row is a figure with checks (the file written, the share of valid points, no NaN
outside the expected set): ``ok`` when every check passes, else ``failed``.

``info`` is left for quantities the paper does not print and no study of the project
measures, shown with their error; ``n/a`` for an estimator that is undefined here (with the
reason); ``missing`` (failed) for a quantity that should be there and is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

N_SIGMA = 2.0

VERDICTS = ("ok", "failed", "info", "n/a", "missing")


def band_around(target: float, tol_abs: float = 0.0, tol_rel: float = 0.0,
                stderr: float | None = None) -> tuple[float, float]:
    """[target − w, target + w], w = tol_abs + tol_rel |target| + N_SIGMA · stderr."""
    w = tol_abs + tol_rel * abs(target)
    if stderr is not None and math.isfinite(stderr):
        w += N_SIGMA * stderr
    return (target - w, target + w)


def _finite(v) -> bool:
    return v is not None and not (isinstance(v, float) and math.isnan(v))


@dataclass
class Check:
    """One check of a figure row: ``what`` was checked, ``passed`` and the numbers behind it."""

    what: str
    passed: bool
    detail: str = ""


@dataclass
class Row:
    id: str
    section: str
    quantity: str
    value: float | None
    stderr: float | None = None
    paper: float | None = None
    reference: float | None = None
    band: tuple[float, float] | None = None
    evidence: str = ""
    settings: str = ""
    note: str = ""
    optional: bool = False  # a missing value is "n/a" (e.g. an estimator undefined here)
    kind: str = "quantity"  # or "figure" (judged by its checks)
    checks: list[Check] = field(default_factory=list)
    job: str = ""  # the catalog job that produced it
    expected: float | None = None  # --quick: the stored expectation the band is around
    count: int | None = None  # the counted points an estimate rests on, where it matters
    required: bool = False  # a band is required (--quick): without one the row is "missing"
    closed_form: bool = False  # the band is a closed form at every size: --quick keeps it
    verdict: str = field(default="", init=False)

    def judge(self) -> str:
        if self.kind == "figure":
            inside = self.band is None or (_finite(self.value)
                                           and self.band[0] <= self.value <= self.band[1])
            missing = self.required and self.band is None
            self.verdict = "ok" if self.checks and all(c.passed for c in self.checks) and \
                inside and not missing else "failed"
        elif not _finite(self.value):
            self.verdict = "n/a" if self.optional else "missing"
        elif self.band is None:
            self.verdict = "missing" if self.required else "info"
        else:
            lo, hi = self.band
            self.verdict = "ok" if lo <= self.value <= hi else "failed"
        return self.verdict

    @property
    def failed(self) -> bool:
        return self.verdict in ("failed", "missing")

    def differs_from_paper(self) -> bool:
        return self.band is not None and self.paper is not None and \
            not self.band[0] <= self.paper <= self.band[1]


@dataclass
class Figure:
    section: str
    caption: str
    path: str
    job: str = ""


def settings_of(attrs: dict) -> str:
    """The integration settings of a result file, in a few words (from its root attributes)."""
    a = attrs
    parts = [f"T = {float(a['horizon']):g}" if "horizon" in a else "",
             f"rtol {float(a['rtol']):g}" if "rtol" in a and a.get("method") != "map" else "",
             "adaptive" if int(a.get("adaptive", 0)) else "",
             f"ω0 {a['omega0_source']}" if "omega0_source" in a else "",
             f"profile {a['profile']}" if a.get("profile", "default") != "default" else ""]
    return ", ".join(p for p in parts if p)
