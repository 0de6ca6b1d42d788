"""`fractaliso prc`: finite phase response curves Z_e(θ) (eq. PRC, Fig. 12), and with
``kind = "infinitesimal"`` the infinitesimal one Z(θ) = ∇Θ(x^γ(θ)) (:func:`run_infinitesimal`).

For θ_k = 2πk/n on the cycle (and optionally a close-up window), Θ(x^γ(θ_k) + e) is computed
for every amplitude ‖e‖ in one batch through the execution layer (chunked, parallel,
checkpointed, resumable), then Z_e(θ_k) = Θ(x^γ(θ_k) + e) − θ_k wrapped to (−π, π].  The
cycle points come from the cycle search (tight tolerances) and share the phase problem's
reference (the observable g and the cycle's ω0): with omega0 = "computed", Θ(x^γ(θ)) = θ up
to the integration error, which a few check points measure.  With omega0 = "paper" the
printed ω0 is off by up to 4e-3 (relative) and Θ drifts by δω·T, a constant shift of the
whole curve: the command warns.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..analysis.floquet import floquet_of
from ..analysis.iprc import FiniteApproach, IprcResult, adjoint_prc, finite_approach
from ..analysis.phase import geodesic_distance
from ..analysis.prc import BoxCount, cycle_states, finite_prc, graph_box_dimension, perturbed_states
from ..config import Config, ConfigError, resolved_json
from ..execution.phases import run_phases
from ..integrate.api import Integrator, failures
from ..results import PrcCurve, PrcResult
from .check import convergence_check
from .common import execution_of, phase_problem, resolve_model
from .cycles import find_cycle
from .observable_check import check_observable
from .phase import phase_gradient
from .psc import direction_vector

TWO_PI = 2.0 * math.pi
TRANSIENT_TOL = 1e-8
"""Above this, the variational transient left at the last period's start is warned about."""


def _box(theta, z, window) -> BoxCount | None:
    try:
        return graph_box_dimension(theta, z, x_range=window)
    except ValueError:
        return None


def direction_label(direction) -> str:
    """How a pulse direction is named: its variable, or "e" for a vector."""
    return direction if isinstance(direction, str) else "e"


def psc_input(cfg: Config, out: Path | None = None, base: Path | None = None) -> Path | None:
    """The psc result ``prc.psc_result`` names, looked for by its file name in the output
    folder ``out`` first (where ``fractaliso psc ... --out`` put it), then as given (relative
    to the working directory), then beside the config (``base``); ConfigError naming the
    missing input when it is in none of them, None when the config names none."""
    pr = cfg.prc
    if not pr.psc_result:
        return None
    given = Path(pr.psc_result)
    places = ([out / given.name] if out is not None else []) + [given]
    if not given.is_absolute() and base is not None:
        places.append(base / given)
    for path in places:
        if path.exists():
            return path
    raise ConfigError("prc.psc_result", f"the input psc result {given.name} is missing (looked "
                      f"in {', '.join(str(p) for p in places)}): run `fractaliso psc` on its "
                      "config with the same --out first, or give prc.beta")


def resolve_beta(cfg: Config, model_name: str, base: Path | None = None,
                 out: Path | None = None) -> tuple[float | None, str]:
    """β for the 1 + β comparison: the config's; else the psc result's (:func:`psc_input`: a
    missing one is an error, never replaced by the paper's value); else none."""
    pr = cfg.prc
    if pr.beta is not None:
        return float(pr.beta), "config"
    path = psc_input(cfg, out, base)
    if path is None:
        return None, "none"
    from ..io.results import read_psc_curve

    try:
        return float(read_psc_curve(path)["beta"]), f"psc result {path}"
    except (OSError, KeyError) as exc:
        raise ConfigError("prc.psc_result", f"{path} is not a readable psc result "
                          f"file ({exc})") from None


def omega0_notes(problem, source: str, cycle, consequence: str) -> list[str]:
    """[a warning] when the configured ω0 is not the cycle's own (what it does: ``consequence``),
    else []."""
    if abs(problem.omega0 - cycle.omega0) <= 1e-12 * cycle.omega0:
        return []
    return [f"phase.omega0 is {source} ({problem.omega0:.10g}), not the cycle's "
            f"({cycle.omega0:.10g}): {consequence}; set phase.omega0 = \"computed\""]


def run_infinitesimal(cfg: Config, workers: int | None = None,
                      scheduler: str | None = None) -> IprcResult:
    """Z(θ) = ∇Θ(x^γ(θ)) at θ_k = 2πk/points by the adjoint method (the cycle search's
    integrator) and by the gradient of the Fourier average (the phase problem's horizon,
    window and integrator); see :mod:`fractaliso_cli.analysis.iprc`."""
    pr = cfg.prc
    model, params = resolve_model(cfg)  # an ODE with a cycle start and a variable g
    check_observable(cfg, model, params)  # (config.checks)
    cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    notes = omega0_notes(problem, source, cycle, "the gradient of the Fourier average is "
                          "not that of the cycle's phase")
    if problem.window == "full":
        notes.append("the gradient of a full-window Fourier average carries an O(1/T) bias "
                     "from the decaying transient of the variational system; set "
                     "phase.window = \"last_period\"")
    if problem.adaptive:
        notes.append(f"the gradient uses the fixed horizon T = {problem.horizon:g} "
                     "(phase.adaptive applies to phases only)")
    cy = cfg.cycle
    tight = Integrator(cy.method, cy.rtol, cy.atol)
    theta, states = cycle_states(model, params, cycle, TWO_PI * np.arange(pr.points) / pr.points,
                                 tight)
    t0 = time.perf_counter()
    adjoint = adjoint_prc(model, params, states, cycle.period, tight, lanes=problem.lanes)
    t1 = time.perf_counter()
    ex = execution_of(cfg.execution, workers, scheduler)
    # Φ error-controlled too: on the cycle x does not excite the transverse modes Φ carries
    gradient = phase_gradient(problem, states, state_control=False,
                              **{**ex.chunked(), "progress": False})
    t2 = time.perf_counter()
    multipliers = floquet_of(adjoint.monodromy, cycle.period).multipliers
    slowest = float(np.abs(multipliers[1])) if len(multipliers) > 1 else 0.0
    transient = slowest ** (problem.window_start / cycle.period)
    if problem.window == "last_period" and transient > TRANSIENT_TOL:
        notes.append(f"the slowest Floquet multiplier |mu_2| = {slowest:.6g} has decayed only "
                     f"to |mu_2|^((T - T0)/T0) = {transient:.3e} by the window's start, which "
                     "bounds the gradient's relative accuracy; raise phase.horizon")
    failed = int(np.count_nonzero(gradient.status))
    if failed:
        notes.append(f"the gradient failed at {failed} of {pr.points} phases "
                     f"({failures(gradient.status)})")
    if failed == pr.points:
        raise ConfigError("phase.horizon", "the Fourier averages of the variational system "
                          "failed at every phase: check phase.horizon, phase.rtol and "
                          "phase.max_steps")
    finite = None
    if pr.direction is not None:
        finite = _finite_approach(cfg, model, problem, states, adjoint.z, ex)
    t3 = time.perf_counter()
    seconds = {"adjoint": t1 - t0, "gradient": t2 - t1}
    if finite is not None:
        seconds["finite"] = t3 - t2
    return IprcResult(problem, source, cycle, theta, states, adjoint, gradient, notes,
                      seconds, transient, finite)


def _finite_approach(cfg: Config, model, problem, states, z, ex) -> FiniteApproach:
    """Θ at x^γ(θ) + |e| ê for each ``prc.amplitude`` and at x^γ(θ), in one batch, against the
    adjoint's Z · ê."""
    pr = cfg.prc
    e_unit = direction_vector(model, pr.direction)
    amps = np.asarray(pr.amplitudes, dtype=float)
    batch = np.vstack([perturbed_states(states, a * e_unit) for a in amps] + [states])
    res, _ = run_phases(problem, batch, **{**ex.chunked(), "progress": False},
                        label=f"{cfg.name} finite")
    ph = res.phase.reshape(len(amps) + 1, len(states))
    label = direction_label(pr.direction)
    return finite_approach(amps, e_unit, label, ph[:-1], ph[-1], z)


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False, progress: bool = True,
        config_dir: Path | None = None, out: Path | None = None) -> PrcResult | IprcResult:
    pr = cfg.prc
    if pr is None:
        raise ValueError("the prc command needs a [prc] table")
    if pr.kind == "infinitesimal":
        return run_infinitesimal(cfg, workers, scheduler)
    model, params = resolve_model(cfg)
    beta, beta_source = resolve_beta(cfg, model.name, config_dir, out)
    check_observable(cfg, model, params)
    cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    notes = omega0_notes(problem, source, cycle, "Θ drifts by (δω0) T = "
                          f"{(problem.omega0 - cycle.omega0) * problem.horizon:+.3g} rad, "
                          "which shifts the whole PRC")
    cy = cfg.cycle
    tight = Integrator(cy.method, cy.rtol, cy.atol)
    e_unit = direction_vector(model, pr.direction)
    label = direction_label(pr.direction)
    amps = np.asarray(pr.amplitudes, dtype=float)

    theta_full, states_full = cycle_states(model, params, cycle,
                                           TWO_PI * np.arange(pr.points) / pr.points, tight)
    sets = [(theta_full, states_full, (0.0, TWO_PI))]
    if pr.closeup is not None:
        w = pr.closeup
        th, st = cycle_states(model, params, cycle, np.linspace(w.start, w.stop, w.points),
                              tight)
        sets.append((th, st, (w.start, w.stop)))
    n_check = min(pr.check_points, pr.points)
    check_idx = np.unique(np.linspace(0, pr.points - 1, n_check).astype(int)) if n_check else \
        np.zeros(0, dtype=int)

    blocks = []
    for _, st, _ in sets:
        for a in amps:
            blocks.append(perturbed_states(st, a * e_unit))
    if pr.reference == "computed":
        blocks.extend(st for _, st, _ in sets)
    else:
        blocks.append(states_full[check_idx])
    batch = np.vstack(blocks)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    res, stats = run_phases(problem, batch, **ex.chunked(),
                            checkpoint_for=checkpoint_for,
                            resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                             label=cfg.name)
    pos = 0
    pieces = []
    for th, _, _ in sets:
        n = len(th)
        ph = res.phase[pos:pos + n * len(amps)].reshape(len(amps), n)
        stt = res.status[pos:pos + n * len(amps)].reshape(len(amps), n)
        pos += n * len(amps)
        pieces.append((ph, stt))
    if pr.reference == "computed":
        refs = []
        for th, _, _ in sets:
            refs.append(res.phase[pos:pos + len(th)])
            pos += len(th)
        check_phase = refs[0][check_idx]
    else:
        refs = [th for th, _, _ in sets]
        check_phase = res.phase[pos:pos + len(check_idx)]
    check_theta = theta_full[check_idx]
    dist = geodesic_distance(check_phase, check_theta)
    check_error = float(np.nanmax(dist)) if np.any(np.isfinite(dist)) else float("nan")
    if np.any(np.isnan(check_phase)):
        notes.append(f"{int(np.isnan(check_phase).sum())} of {len(check_phase)} check points "
                     "on the cycle have no phase (integration failed)")
    curves = []
    for (th, st, window), (ph, stt), ref in zip(sets, pieces, refs):
        z = finite_prc(ph, ref[None, :])
        curves.append(PrcCurve(th, st, ph, z, stt, np.asarray(ref), window,
                               [_box(th, z[k], window) for k in range(len(amps))]))
    if not np.any(np.isfinite(curves[0].z)):
        raise ConfigError("prc.amplitude", "every perturbed point x^γ(θ) + e is outside the "
                          "basin of the cycle (all phases NaN): use a smaller amplitude")
    check = None
    if cfg.check.sample:
        check = convergence_check(problem, batch, res.phase, cfg.check, cfg.seed,
                                  workers=ex.workers)
    return PrcResult(problem, source, cycle, e_unit, label, amps, pr.reference, curves[0],
                     curves[1] if len(curves) > 1 else None, check_theta, check_phase,
                     check_error, beta, beta_source, notes, stats, res.converged, res.horizon,
                     check)
