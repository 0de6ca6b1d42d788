"""`fractaliso network`: the network reliability experiment (Sec. V, Fig. 13, Appendix D).

For every model: N neurons with phases θ_k drawn uniformly on the cycle, a common pulse e of
size ‖e‖ = f × V_range along the direction variable for every fraction f, and a slightly
perturbed pulse e (1 + ξ_k/‖e‖) with ξ_k ~ N(0, (noise × V_range)²).  The phase error is the
geodesic distance Δθ_k = d(Θ(x^γ(θ_k) + e), Θ(x^γ(θ_k) + e (1 + ξ_k/‖e‖))); both states are
formed by the same expression (with ξ = 0 for the first), so ξ = 0 gives Δθ = 0 exactly.

Random numbers: for each model and repetition r, one generator
``default_rng(SeedSequence([seed, crc32(model name), r]))`` draws the phases first (N values,
or N per pulse size with phases = "per_pulse"), then the standard normals of ξ (N per pulse
size), up front; so the same seed gives the same table whatever the chunking, the number of
workers, or which other models run beside it.

Every phase of every model goes through the execution layer in one batch (rows tagged with
their model), chunked, parallel and checkpointed like any phase portrait.
"""

from __future__ import annotations

import json
import math
import zlib
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem, geodesic_distance
from ..analysis.prc import cycle_states
from ..config import Config, resolved_json
from ..config.network import NetworkRun, member_label
from ..execution.engine import run_chunked
from ..execution.phases import PHASE_FIELDS, phase_arrays
from ..integrate.api import Integrator
from ..paper import BETA, NETWORK_MAX, NETWORK_MEAN, paper_row
from ..results import MemberResult, NetworkResult
from .check import convergence_check
from .common import execution_of, phase_problem, resolve_model
from .cycles import find_cycle
from .observable_check import check_observable

TWO_PI = 2.0 * math.pi


def member_rng(seed: int, model_name: str, repetition: int) -> np.random.Generator:
    """The generator of one model's repetition (independent of everything else in the run)."""
    key = zlib.crc32(model_name.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence([seed % 2**63, key, repetition]))


def draw(seed: int, model_name: str, repetitions: int, n_pulses: int, neurons: int,
         per_pulse: bool) -> tuple[np.ndarray, np.ndarray]:
    """Phases θ (R, P, N) in [0, 2π) and standard normals z (R, P, N) (ξ = σ z)."""
    theta = np.empty((repetitions, n_pulses, neurons))
    z = np.empty((repetitions, n_pulses, neurons))
    for r in range(repetitions):
        rng = member_rng(seed, model_name, r)
        if per_pulse:
            theta[r] = rng.uniform(0.0, TWO_PI, size=(n_pulses, neurons))
        else:
            theta[r] = rng.uniform(0.0, TWO_PI, size=neurons)[None, :]
        z[r] = rng.standard_normal((n_pulses, neurons))
    return theta, z


def pulse_pair(base: np.ndarray, e: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x + e and x + e (1 + ξ/‖e‖), by one expression (so ξ = 0 reproduces x + e exactly).

    base (..., n) states on the cycle, e (..., n) pulses, xi (...) perturbations."""
    norm = np.linalg.norm(e, axis=-1)

    def kick(x):
        return base + e * (1.0 + x / norm)[..., None]

    return kick(np.zeros_like(xi)), kick(xi)


def multi_phase_arrays(problems: tuple[PhaseProblem, ...], rows: np.ndarray) -> dict:
    """One chunk of a multi-model batch: column 0 is the member index, then its state
    (padded with zeros to the widest model).  Picklable for Dask through functools.partial."""
    n = rows.shape[0]
    out = {name: np.full(n, fill, dtype=dtype) for name, (dtype, fill) in PHASE_FIELDS.items()}
    which = rows[:, 0].astype(np.int64)
    for m in np.unique(which):
        sel = which == m
        pb = problems[m]
        res = phase_arrays(pb, np.ascontiguousarray(rows[sel, 1:1 + pb.model.dim]))
        for name in PHASE_FIELDS:
            out[name][sel] = res[name]
    return out


@dataclass
class _Setup:
    cfg: Config
    label: str
    model: object
    cycle: CycleResult
    problem: PhaseProblem
    source: str
    direction: str
    v_range: float
    beta: float | None
    beta_source: str
    theta: np.ndarray
    xi: np.ndarray
    x_e: np.ndarray  # (R, P, N, dim)
    x_tilde: np.ndarray


def _setup(cfg: Config, *, seed: int) -> _Setup:
    net = cfg.network
    model, params = resolve_model(cfg)
    check_observable(cfg, model, params)
    cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    var = net.direction or model.variables[0]
    j = model.index(var)
    v_range = float(cycle.ranges[j, 1] - cycle.ranges[j, 0])
    fractions = np.asarray(net.pulse_fractions, dtype=float)
    R, P, N = net.repetitions, len(fractions), net.neurons
    theta, z = draw(seed, model.name, R, P, N, net.phases == "per_pulse")
    xi = net.noise * v_range * z
    cy = cfg.cycle
    used, states = cycle_states(model, params, cycle, theta.ravel(),
                                Integrator(cy.method, cy.rtol, cy.atol))
    theta = used.reshape(theta.shape)
    base = states.reshape(R, P, N, model.dim)
    e = np.zeros((R, P, N, model.dim))
    e[..., j] = (fractions * v_range)[None, :, None]
    x_e, x_tilde = pulse_pair(base, e, xi)
    if net.beta is not None:
        beta, beta_source = float(net.beta), "config"
    elif model.name in BETA:
        beta, beta_source = BETA[model.name], "paper (Fig. 11)"
    else:
        beta, beta_source = None, "none"
    return _Setup(cfg, member_label(cfg), model, cycle, problem, source, var, v_range, beta,
                  beta_source, theta, xi, x_e, x_tilde)


def _sort_key(m: MemberResult):
    return math.inf if m.beta is None else m.beta


def run(run_spec: NetworkRun, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> NetworkResult:
    net = run_spec.network
    setups = [_setup(cfg, seed=run_spec.seed) for cfg in run_spec.members]
    width = 1 + max(s.model.dim for s in setups)
    blocks = []
    for i, s in enumerate(setups):
        for x in (s.x_e, s.x_tilde):
            flat = x.reshape(-1, s.model.dim)
            rows = np.zeros((len(flat), width))
            rows[:, 0] = i
            rows[:, 1:1 + s.model.dim] = flat
            blocks.append(rows)
    batch = np.vstack(blocks)
    problems = tuple(s.problem for s in setups)
    ex = execution_of(run_spec.execution, workers, scheduler, progress)
    resolved = {"network_members": [json.loads(resolved_json(c)) for c in run_spec.members]}
    out, stats = run_chunked(partial(multi_phase_arrays, problems), batch, PHASE_FIELDS,
                             **ex.chunked(),
                             checkpoint_for=checkpoint_for, resolved=resolved, fresh=fresh,
                              label=run_spec.name)
    members = []
    pos = 0
    for s in setups:
        shape = s.theta.shape
        n = s.theta.size
        ph = out["phase"][pos:pos + n].reshape(shape)
        pt = out["phase"][pos + n:pos + 2 * n].reshape(shape)
        status = np.stack([out["status"][pos:pos + n].reshape(shape),
                           out["status"][pos + n:pos + 2 * n].reshape(shape)], axis=-1)
        nfev = np.stack([out["nfev"][pos:pos + n].reshape(shape),
                         out["nfev"][pos + n:pos + 2 * n].reshape(shape)], axis=-1)
        pos += 2 * n
        err = geodesic_distance(ph, pt)
        conv = np.stack([out["converged"][pos - 2 * n:pos - n].reshape(shape),
                         out["converged"][pos - n:pos].reshape(shape)], axis=-1)
        hor = np.stack([out["horizon"][pos - 2 * n:pos - n].reshape(shape),
                        out["horizon"][pos - n:pos].reshape(shape)], axis=-1)
        check = None
        if s.cfg.check.sample:
            check = convergence_check(s.problem, s.x_e.reshape(-1, s.model.dim), ph.ravel(),
                                      s.cfg.check, run_spec.seed,
                                      workers=ex.workers)
        members.append(MemberResult(s.label, s.model.name, s.model.title, s.beta,
                                    s.beta_source, s.direction, s.v_range, s.cycle, s.source,
                                    s.problem, s.theta, s.xi, ph, pt, status, nfev, err, conv,
                                    hor, check))
    if net.sort == "beta":
        members.sort(key=_sort_key)
    return NetworkResult(run_spec.name, run_spec.description, run_spec.seed, net.neurons,
                         net.noise, np.asarray(net.pulse_fractions, dtype=float),
                         np.asarray(net.thresholds, dtype=float), net.repetitions, net.phases,
                         net.sort, members, stats)


# ---- tables (Appendix D) ---------------------------------------------------------------

def _fmt(v) -> str:
    return "—" if v is None or not np.isfinite(v) else f"{v:.2e}"


def _fmt_frac(v) -> str:
    return "—" if v is None or not np.isfinite(v) else f"{v:.2f}"


def _agg(a: np.ndarray, axis: int = 1):
    """median, min and max over repetitions (axis 1 of (member, repetition, ...))."""
    with np.errstate(all="ignore"):
        return np.median(a, axis=axis), np.min(a, axis=axis), np.max(a, axis=axis)


def markdown_tables(res: NetworkResult) -> str:
    """The Appendix D tables (mean and maximum phase error per pulse size), the Fig. 13(b)
    fractions, and the run's settings, with the paper's values beside ours."""
    R = res.repetitions
    labels = [m.label for m in res.members]
    lines = [f"# Network reliability: {res.name}", ""]
    if res.description:
        lines += [res.description, ""]
    drawn = ("shared by every pulse size" if res.phases_mode == "shared"
             else "drawn per pulse size")
    lines += [f"{res.neurons} neurons per network, noise σ = {res.noise:g} × V_range, seed "
              f"{res.seed}, {R} repetition{'s' if R > 1 else ''} (phases {drawn}); "
              f"models {'sorted by β' if res.sort == 'beta' else 'in config order'}."
              + (" Values are the median over repetitions; the spread is below." if R > 1
                 else ""), ""]
    lines += ["| model | β | β from | V_range | T0 | ω0 (source) | observable | horizon | rtol "
              "| failed |", "|---|---|---|---|---|---|---|---|---|---|"]
    for m in res.members:
        pb = m.problem
        lines.append(
            f"| {m.label} ({m.model}) | {'—' if m.beta is None else f'{m.beta:.2f}'} | "
            f"{m.beta_source} | {m.v_range:.6g} | {m.cycle.period:.6g} | {pb.omega0:.8g} "
            f"({m.omega0_source}) | {pb.observable.text} | {pb.horizon:g} | "
            f"{pb.integrator.rtol:g} | {m.n_failed}/{m.error.size} |")
    lines.append("")
    head = "| pulse size ‖e‖ | " + " | ".join(f"{lab} | paper" for lab in labels) + " |"
    sep = "|---|" + "---|---|" * len(labels)
    for title, per_pulse, overall, table, last in (
            ("Mean phase error (Appendix D, Table table_network_mean)", res.mean_error(),
             res.overall_mean(), NETWORK_MEAN, "Mean"),
            ("Maximum phase error (Appendix D, Table table_network_max)", res.max_error(),
             res.overall_max(), NETWORK_MAX, "Maximum")):
        med, lo, hi = _agg(per_pulse)
        omed, olo, ohi = _agg(overall)
        lines += [f"## {title}", "", "The largest fractaliso value of each row is in bold.", "",
                  head, sep]
        rows = [(f"{f:g} × V_range", med[:, p], f) for p, f in enumerate(res.pulse_fractions)]
        rows.append((last, omed, None))
        for name, vals, f in rows:
            top = np.nanargmax(vals) if np.any(np.isfinite(vals)) else -1
            cells = []
            for k, m in enumerate(res.members):
                v = _fmt(vals[k])
                cells += [f"**{v}**" if k == top else v, _fmt(paper_row(table, m.model, f))]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
        if R > 1:
            lines += [f"Spread over {R} repetitions (min – max):", "",
                      "| pulse size ‖e‖ | " + " | ".join(labels) + " |",
                      "|---|" + "---|" * len(labels)]
            for p, f in enumerate(res.pulse_fractions):
                lines.append(f"| {f:g} × V_range | " + " | ".join(
                    f"{_fmt(lo[k, p])} – {_fmt(hi[k, p])}" for k in range(len(labels))) + " |")
            lines.append(f"| {last} | " + " | ".join(
                f"{_fmt(olo[k])} – {_fmt(ohi[k])}" for k in range(len(labels))) + " |")
            lines.append("")
    fmed, flo, fhi = _agg(res.overall_frac_above())
    lines += ["## Fraction of neurons with Δθ above a threshold (Fig. 13(b), all pulse sizes)",
              "", "| Δθ > | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    for t, thr in enumerate(res.thresholds):
        cells = [_fmt_frac(fmed[k, t]) + (f" ({_fmt_frac(flo[k, t])} – {_fmt_frac(fhi[k, t])})"
                                           if R > 1 else "") for k in range(len(labels))]
        lines.append(f"| {thr:g} | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


CSV_HEADER = ("label,model,beta,pulse_fraction,statistic,repetition,value,paper")


def csv_rows(res: NetworkResult) -> list[str]:
    """Long-format rows (one value per line, for diffing): pulse_fraction 'all' is the
    table's summary row; repetition is an index or 'median', 'min', 'max'."""
    out = [CSV_HEADER]
    stats = {"mean_error": (res.mean_error(), res.overall_mean(), NETWORK_MEAN),
             "max_error": (res.max_error(), res.overall_max(), NETWORK_MAX)}
    fr, ofr = res.frac_above(), res.overall_frac_above()
    for t, thr in enumerate(res.thresholds):
        stats[f"frac_above_{thr:g}"] = (fr[..., t], ofr[..., t], None)

    def num(v):
        return "" if v is None or not np.isfinite(v) else f"{v:.6e}"

    for k, m in enumerate(res.members):
        beta = "" if m.beta is None else f"{m.beta:g}"
        for stat, (per_pulse, overall, table) in stats.items():
            cols = [(f"{f:g}", per_pulse[k, :, p], f) for p, f in enumerate(res.pulse_fractions)]
            cols.append(("all", overall[k], None))
            for fname, vals, f in cols:
                paper = num(paper_row(table, m.model, f)) if table is not None else ""
                reps = [(str(r), vals[r]) for r in range(res.repetitions)]
                if res.repetitions > 1:
                    with np.errstate(all="ignore"):
                        reps += [("median", np.median(vals)), ("min", np.min(vals)),
                                 ("max", np.max(vals))]
                for rname, v in reps:
                    out.append(f"\"{m.label}\",{m.model},{beta},{fname},{stat},{rname},{num(v)},"
                               f"{paper}")
    return out
