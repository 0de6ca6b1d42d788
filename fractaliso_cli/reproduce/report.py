"""Report rows, their verdicts, and the Markdown / HTML / JSON renderings.

A row compares one quantity with a target (the paper's value, an independent reference, or in
``--quick`` mode a stored expectation) within a tolerance: |value − target| <=
tol_abs + tol_rel |target| + n_sigma · stderr.  Rows marked ``explained`` differ from the paper
for a documented reason (e.g. the paper's horizon does not converge the phases): they are
reported, with the reason, but do not fail the run.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from ..results.rows import N_SIGMA, Figure, Row  # noqa: F401  (re-exported)


@dataclass
class SectionCost:
    """Seconds spent on one section: in this invocation, and as recorded for its results over
    every invocation that computed them (``recorded`` of ``jobs`` jobs have a record)."""

    section: str
    this_run_s: float = 0.0
    wall_s: float = 0.0
    cpu_s: float = 0.0
    jobs: int = 0
    recorded: int = 0


def _cost_table(costs: list[SectionCost]) -> list[list[str]]:
    """The Compute time table, header first, one row per section and a total."""
    total = sum(c.wall_s for c in costs) or 1.0
    table = [["section", "this run (s)", "results: wall (s)", "share", "CPU (s)",
              "jobs recorded"]]
    table += [[c.section, f"{c.this_run_s:.0f}", f"{c.wall_s:.0f}",
               f"{100 * c.wall_s / total:.0f}%", f"{c.cpu_s:.0f}", f"{c.recorded} of {c.jobs}"]
              for c in costs]
    table.append(["all", f"{sum(c.this_run_s for c in costs):.0f}",
                  f"{sum(c.wall_s for c in costs):.0f}", "100%",
                  f"{sum(c.cpu_s for c in costs):.0f}",
                  f"{sum(c.recorded for c in costs)} of {sum(c.jobs for c in costs)}"])
    return table


def _cost_lines(costs: list[SectionCost]) -> list[str]:
    header, *body = _cost_table(costs)
    return ["## Compute time", "",
            "Recorded over every invocation that computed the results (interrupted and "
            "resumed ones included); \"this run\" is what this invocation computed.", "",
            "| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in body), ""]


def judge_all(rows: list[Row]) -> list[Row]:
    for r in rows:
        r.judge()
    return rows


def _fmt(v, digits=6) -> str:
    if v is None:
        return "–"
    if isinstance(v, float) and math.isnan(v):
        return "NaN"
    return f"{v:.{digits}g}"


def to_markdown(rows: list[Row], figures: list[Figure], *, title: str, preamble: str,
                costs: list[SectionCost] | None = None) -> str:
    out = [f"# {title}", "", preamble, ""]
    sections = list(dict.fromkeys([r.section for r in rows] + [f.section for f in figures]))
    for sec in sections:
        out += [f"## {sec}", "",
                "| quantity | paper | reference | fractaliso | ± | target | verdict | settings |"
                " note |", "|---|---|---|---|---|---|---|---|---|"]
        for r in (r for r in rows if r.section == sec):
            out.append(f"| {r.quantity} | {_fmt(r.paper)} | {_fmt(r.reference, 10)} | "
                       f"{_fmt(r.value, 10)} | {_fmt(r.stderr, 2)} | {_fmt(r.target, 10)} | "
                       f"**{r.verdict}** | {r.settings} | {r.note} |")
        figs = [f for f in figures if f.section == sec]
        if figs:
            out.append("")
            for f in figs:
                out += [f"**{f.caption}**", "", f"![{f.caption}]({f.path})", ""]
        out.append("")
    failed = [r.id for r in rows if r.failed]
    out += ["## Summary", "", f"{len(rows)} rows: {sum(r.verdict == 'ok' for r in rows)} ok, "
            f"{sum(r.verdict == 'explained' for r in rows)} explained, "
            f"{sum(r.verdict == 'info' for r in rows)} info, "
            f"{sum(r.verdict == 'n/a' for r in rows)} n/a, {len(failed)} failed"
            + (f" ({', '.join(failed)})" if failed else "") + ".", ""]
    if costs:
        out += _cost_lines(costs)
    return "\n".join(out).rstrip("\n") + "\n"


def to_html(markdown_rows: list[Row], figures: list[Figure], *, title: str, preamble: str,
            root: Path, costs: list[SectionCost] | None = None) -> str:
    """A self-contained page (figures embedded as base64), viewable offline."""
    parts = [f"<!doctype html><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
             "font-size:13px}.ok{color:#080}.off,.missing{color:#c00;font-weight:bold}"
             ".explained{color:#a60}img{max-width:100%}</style>",
             f"<h1>{html.escape(title)}</h1><p>{html.escape(preamble)}</p>"]
    sections = list(dict.fromkeys([r.section for r in markdown_rows] +
                                  [f.section for f in figures]))
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec)}</h2><table><tr><th>quantity</th><th>paper</th>"
                     "<th>reference</th><th>fractaliso</th><th>±</th><th>target</th>"
                     "<th>verdict</th><th>settings</th><th>note</th></tr>")
        for r in (r for r in markdown_rows if r.section == sec):
            cells = [r.quantity, _fmt(r.paper), _fmt(r.reference, 10), _fmt(r.value, 10),
                     _fmt(r.stderr, 2), _fmt(r.target, 10)]
            parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells)
                         + f"<td class='{r.verdict}'>{r.verdict}</td><td>"
                         f"{html.escape(r.settings)}</td><td>{html.escape(r.note)}</td></tr>")
        parts.append("</table>")
        for f in (f for f in figures if f.section == sec):
            p = root / f.path
            if p.exists():
                data = base64.b64encode(p.read_bytes()).decode()
                parts.append(f"<figure><img src='data:image/png;base64,{data}'><figcaption>"
                             f"{html.escape(f.caption)}</figcaption></figure>")
    if costs:
        header, *body = _cost_table(costs)
        parts.append("<h2>Compute time</h2><table><tr>"
                     + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr>"
                     + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row)
                               + "</tr>" for row in body) + "</table>")
    return "\n".join(parts)


def to_json(rows: list[Row], figures: list[Figure], **meta) -> str:
    return json.dumps({**meta, "rows": [asdict(r) for r in rows],
                       "figures": [asdict(f) for f in figures],
                       "failed": [r.id for r in rows if r.failed]}, indent=1, default=float)
