"""Report rows, their verdicts, and the Markdown / HTML / JSON renderings.

Every quantity row carries a band [lo, hi] and the evidence it comes from (see
:mod:`fractaliso_cli.results.rows`): inside, ok; outside, failed.  Figure rows are judged by
their checks.  A quick report (``report.quick.*``) and a full-size one (``report.*``) live side
by side in an output folder; :func:`merge` puts the rows of a ``--only`` run into the existing
report instead of replacing it.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..results.rows import N_SIGMA, VERDICTS, Check, Figure, Row  # noqa: F401  (re-exported)


def report_stem(quick: bool) -> str:
    """``report.quick`` or ``report``: the file names (.md, .html, .json) of the two kinds."""
    return "report.quick" if quick else "report"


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


def _band(r: Row) -> str:
    if r.band is None:
        return "–"
    lo, hi = r.band
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "none"
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    if half <= 1e-6 * abs(mid):  # a tight band: its centre to the digits that matter
        return f"{mid:.12g} ± {half:.1g}"
    return f"[{_fmt(lo, 4)}, {_fmt(hi, 4)}]"


def _checks(r: Row) -> str:
    return "; ".join(f"{'✓' if c.passed else '✗'} {c.what}" + (f" ({c.detail})" if c.detail
                                                               else "") for c in r.checks)


def _note(r: Row) -> str:
    parts = [p for p in (_checks(r), r.note) if p]
    if r.count is not None and "counted" not in r.note:
        parts.append(f"{r.count} counted points")
    return "; ".join(parts)


def _cells(r: Row, quick: bool) -> list[str]:
    cells = [r.quantity + (" (figure)" if r.kind == "figure" else ""), _fmt(r.paper),
             _fmt(r.reference, 10), _fmt(r.value, 10), _fmt(r.stderr, 2), _band(r)]
    if quick:
        cells.append(_fmt(r.expected, 10))
    return cells + [r.verdict, r.evidence, r.settings, _note(r)]


def _header(quick: bool) -> list[str]:
    return (["quantity", "paper", "reference", "fractaliso", "±", "band"]
            + (["expected"] if quick else []) + ["verdict", "evidence", "settings", "note"])


def summary(rows: list[Row]) -> str:
    failed = [r.id for r in rows if r.failed]
    counts = ", ".join(f"{sum(r.verdict == v for r in rows)} {v}" for v in VERDICTS
                       if v not in ("failed", "missing"))
    return (f"{len(rows)} rows ({sum(r.kind == 'figure' for r in rows)} figures): {counts}, "
            f"{len(failed)} failed" + (f" ({', '.join(failed)})" if failed else ""))


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def to_markdown(rows: list[Row], figures: list[Figure], *, title: str, preamble: str,
                costs: list[SectionCost] | None = None, quick: bool = False) -> str:
    out = [f"# {title}", "", preamble, ""]
    sections = list(dict.fromkeys([r.section for r in rows] + [f.section for f in figures]))
    header = _header(quick)
    for sec in sections:
        out += [f"## {sec}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in (r for r in rows if r.section == sec):
            cells = [_md_cell(c) for c in _cells(r, quick)]
            k = header.index("verdict")
            cells[k] = f"**{cells[k]}**"
            out.append("| " + " | ".join(cells) + " |")
        figs = [f for f in figures if f.section == sec]
        if figs:
            out.append("")
            for f in figs:
                out += [f"**{f.caption}**", "", f"![{f.caption}]({f.path})", ""]
        out.append("")
    out += ["## Summary", "", summary(rows) + ".", ""]
    if costs:
        out += _cost_lines(costs)
    return "\n".join(out).rstrip("\n") + "\n"


def to_html(markdown_rows: list[Row], figures: list[Figure], *, title: str, preamble: str,
            root: Path, costs: list[SectionCost] | None = None, quick: bool = False) -> str:
    """A self-contained page (figures embedded as base64), viewable offline."""
    parts = [f"<!doctype html><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;max-width:1400px;margin:auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
             "font-size:13px}.ok{color:#080}.failed,.missing{color:#c00;font-weight:bold}"
             ".info,.n\\/a{color:#666}img{max-width:100%}</style>",
             f"<h1>{html.escape(title)}</h1><p>{html.escape(preamble)}</p>"]
    sections = list(dict.fromkeys([r.section for r in markdown_rows] +
                                  [f.section for f in figures]))
    header = _header(quick)
    k = header.index("verdict")
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec)}</h2><table><tr>"
                     + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
        for r in (r for r in markdown_rows if r.section == sec):
            cells = _cells(r, quick)
            parts.append("<tr>" + "".join(
                f"<td class='{html.escape(r.verdict)}'>{html.escape(c)}</td>" if i == k
                else f"<td>{html.escape(c)}</td>" for i, c in enumerate(cells)) + "</tr>")
        parts.append("</table>")
        for f in (f for f in figures if f.section == sec):
            p = root / f.path
            if p.exists():
                data = base64.b64encode(p.read_bytes()).decode()
                parts.append(f"<figure><img src='data:image/png;base64,{data}'><figcaption>"
                             f"{html.escape(f.caption)}</figcaption></figure>")
    parts.append(f"<h2>Summary</h2><p>{html.escape(summary(markdown_rows))}.</p>")
    if costs:
        header, *body = _cost_table(costs)
        parts.append("<h2>Compute time</h2><table><tr>"
                     + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr>"
                     + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row)
                               + "</tr>" for row in body) + "</table>")
    return "\n".join(parts)


def _nan_free(v):
    """JSON has no NaN: None in its place (a band that admits no value is [null, null])."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _nan_free(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_nan_free(x) for x in v]
    return v


def to_json(rows: list[Row], figures: list[Figure], **meta) -> str:
    counts = {v: sum(r.verdict == v for r in rows) for v in VERDICTS}
    return json.dumps(_nan_free({**meta, "rows": [{**asdict(r), "verdict": r.verdict}
                                                  for r in rows],
                                 "figures": [asdict(f) for f in figures], "counts": counts,
                                 "failed": [r.id for r in rows if r.failed]}),
                      indent=1, default=float)


def row_from_json(d: dict) -> Row:
    """A row as stored in report.json (its verdict as judged then)."""
    names = {f.name for f in fields(Row) if f.init}
    kw = {k: v for k, v in d.items() if k in names}
    if kw.get("band") is not None:
        kw["band"] = tuple(math.nan if x is None else x for x in kw["band"])
    kw["checks"] = [Check(**c) for c in kw.get("checks", [])]
    r = Row(**kw)
    r.verdict = d.get("verdict", "")
    return r


def merge(previous: dict, rows: list[Row], figures: list[Figure], jobs_now: set[str],
          order: list[str]) -> tuple[list[Row], list[Figure]]:
    """The rows and figures of ``previous`` (a report.json) with those of the jobs run now
    replaced by ``rows``/``figures``, in catalog order (``order``: the job ids)."""
    keep = [row_from_json(d) for d in previous.get("rows", []) if d.get("job") not in jobs_now]
    keep_f = [Figure(**f) for f in previous.get("figures", []) if f.get("job") not in jobs_now]
    rank = {j: k for k, j in enumerate(order)}

    def key(x):
        return rank.get(x.job, len(rank))

    return (sorted(keep + rows, key=key), sorted(keep_f + figures, key=key))
