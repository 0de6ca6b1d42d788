"""`fractaliso psc`: the phase sensitivity coefficient on a set A (Sec. IV, Appendix C).

All phases of a run — the n_pt sample points x_k and their neighbours x_k ± ε e for every ε —
go through the execution layer as one batch, so a study is chunked, parallel, checkpointed and
resumable like any phase portrait.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import portable
from ..analysis.sensitivity import (
    LargestLinearRegion,
    Region,
    SensitivityResult,
    SmallestEpsilonRegion,
    estimate_sensitivity,
    resolvable_epsilon,
)
from ..config import Config, ConfigError, SegmentSpec, resolved_json
from ..execution.phases import run_phases
from ..models import Model
from ..results import PscResult
from . import placement
from .check import convergence_check
from .common import execution_of, phase_problem, resolve_model


def direction_vector(model: Model, direction) -> np.ndarray:
    """Unit vector e from a variable name or a vector."""
    if isinstance(direction, str):
        e = np.zeros(model.dim)
        e[model.index(direction)] = 1.0
        return e
    e = np.asarray(direction, dtype=float)
    norm = portable.norm(e)
    if norm == 0:
        raise ValueError("psc.direction has zero length")
    return e / norm


def segment_points(seg: SegmentSpec, model: Model,
                   coord: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points of the segment A: (coordinates (n,), states (n, dim)); by default its n_pt
    equally spaced points from start to stop."""
    if coord is None:
        coord = np.linspace(seg.start, seg.stop, seg.num)
    x = np.empty((len(coord), model.dim))
    x[:, model.index(seg.variable)] = coord
    for var, value in seg.fixed.items():
        x[:, model.index(var)] = value
    return coord, x


def neighbour_batch(x: np.ndarray, e: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Rows: the n sample points, then x_k − ε_j e and x_k + ε_j e for every (k, j):
    shape (n (1 + 2 m), dim), minus block then plus block, each in (k, j) C order."""
    shift = eps[None, :, None] * e[None, None, :]
    minus = (x[:, None, :] - shift).reshape(-1, x.shape[1])
    plus = (x[:, None, :] + shift).reshape(-1, x.shape[1])
    return np.vstack([x, minus, plus])


def split_phases(phase: np.ndarray, n: int, m: int):
    """Undo :func:`neighbour_batch`: (center (n,), minus (n, m), plus (n, m))."""
    return phase[:n], phase[n:n + n * m].reshape(n, m), phase[n + n * m:].reshape(n, m)


def fit_settings(fit_range, tolerance: float) -> tuple[tuple[float, float] | None, Region]:
    """(fixed fit range or None, region) of ``psc.fit_range`` and ``psc.fit_tolerance``:
    `auto` the largest linear region, `small_epsilon` the flat run reaching the smallest ε, a
    pair a fixed range."""
    if fit_range == "small_epsilon":
        return None, SmallestEpsilonRegion(tolerance)
    fixed = None if fit_range == "auto" else tuple(fit_range)
    return fixed, LargestLinearRegion(tolerance)


def estimate(cfg: Config, center, minus, plus, eps, points=None, *,
             model: Model | None = None) -> SensitivityResult:
    """Both estimators with the config's fit settings and seed; ε that double precision does
    not resolve at ``points`` (default: the config's set A) stay out of automatic fits.
    ``model``: the config's, when the caller has resolved it."""
    ps = cfg.psc
    fit_range, region = fit_settings(ps.fit_range, ps.fit_tolerance)
    return estimate_sensitivity(center, minus, plus, eps, delta_theta=ps.delta_theta,
                                fit_range=fit_range, region=region,
                                n_boot=ps.bootstrap, rng=np.random.default_rng(cfg.seed),
                                resolvable=resolvable_at(cfg, points, model=model))


def slope_summary(s: SensitivityResult) -> list[str]:
    """Lines for the run summary: the local slopes d ln⟨f⟩ / d ln ε per interval of ε (the
    fitted intervals in brackets, those starting below the ε double precision resolves in
    parentheses); where an automatic range leaves out smaller resolved ε whose slope
    differs, a second line with β fitted over the smallest-ε flat region (what
    ``psc.fit_range = "small_epsilon"`` fits)."""
    slopes = s.local_slopes
    unresolved = s.epsilon[:-1] < s.resolvable
    words = []
    for k, v in enumerate(slopes):
        text = f"({v:.3f})" if unresolved[k] else f"{v:.3f}"
        if k == s.fit.lo:
            text = "[" + text
        if k == s.fit.hi - 1:
            text += "]"
        words.append(text)
    marks = "fitted in brackets" + (", unresolved in parentheses" if unresolved.any() else "")
    lines = [f"local slope d ln<f>/d ln epsilon per interval of epsilon from "
             f"{s.epsilon[0]:.2e} to {s.epsilon[-1]:.2e} ({marks}): " + " ".join(words)]
    alt = s.small_epsilon
    if alt is not None:
        lines.append(
            f"the local slope of <f> is not constant over the resolved epsilon: the fit "
            f"range [{s.fit.eps_range[0]:.2e}, {s.fit.eps_range[1]:.2e}] leaves out smaller "
            f"epsilon; over the smallest-epsilon flat range [{alt.eps_range[0]:.2e}, "
            f"{alt.eps_range[1]:.2e}] (psc.fit_range = \"small_epsilon\") beta = "
            f"{1.0 - alt.slope:.4f} +- {alt.stderr:.4f}")
    return lines


def resolvable_at(cfg: Config, points=None, *, model: Model | None = None) -> float:
    """:func:`~..analysis.sensitivity.resolvable_epsilon` of ``points`` (default: the set A
    of cfg) and of the model's reference point on the cycle, where it has one.  ``model``:
    the config's, when the caller has resolved it."""
    if model is None:
        model, _ = resolve_model(cfg)
    if points is None:
        if not isinstance(cfg.psc.segment, SegmentSpec):  # placed automatically, or none
            return 0.0
        _, points = segment_points(cfg.psc.segment, model)
    states = [np.atleast_2d(np.asarray(points, dtype=float))]
    if model.reference is not None:
        states.append(np.atleast_2d(np.asarray(model.reference.point, dtype=float)))
    return resolvable_epsilon(np.concatenate([s.ravel() for s in states]))


def require_basin(center: np.ndarray, field: str = "psc.segment") -> None:
    if not np.any(np.isfinite(center)):
        raise ConfigError(field, "every sample point is outside the basin of the cycle "
                          "(all phases NaN): move the set A")


def placement_path(result_path: Path | None) -> Path | None:
    """Where the placement field of a result is checkpointed and written: <name>.place.h5."""
    if result_path is None:
        return None
    return result_path.with_name(result_path.name.removesuffix(".psc.h5") + ".place.h5")


def round_path(result_path: Path, k: int) -> Path:
    """Where round ``k`` of a stratified run is checkpointed: beside the result, as the
    checkpoint of a result named <name>.psc.h5.round<k>."""
    return result_path.with_name(f"{result_path.name}.round{k}")


def round_folders(result_path: Path) -> list[Path]:
    """The checkpoint folders of a stratified run's rounds beside ``result_path``."""
    return sorted(result_path.parent.glob(f".{result_path.name}.round*.chunks"))


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> PscResult:
    ps = cfg.psc
    if ps is None:
        raise ValueError("the psc command needs a [psc] table")
    model, params = resolve_model(cfg)
    problem, source = phase_problem(cfg, model, params)
    found = None
    segment = ps.segment
    if segment == "auto":
        found = placement.run(cfg, workers=workers, scheduler=scheduler,
                              checkpoint_for=placement_path(checkpoint_for), fresh=fresh,
                              progress=progress)
        segment = placement.chosen_segment(found, cfg)
    e = direction_vector(model, ps.direction)
    eps = np.asarray(ps.epsilons, dtype=float)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    if ps.sampling == "stratified":
        return _run_stratified(cfg, problem, source, model, segment, e, eps, ex, found,
                               checkpoint_for, fresh)
    coord, x = segment_points(segment, model)
    batch = neighbour_batch(x, e, eps)
    res, stats = run_phases(problem, batch, **ex.chunked(),
                            checkpoint_for=checkpoint_for,
                            resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                             label=cfg.name)
    center, minus, plus = split_phases(res.phase, len(coord), len(eps))
    require_basin(center)
    sens = estimate(cfg, center, minus, plus, eps, x, model=model)
    check = None
    if cfg.check.sample:
        check = convergence_check(problem, batch, res.phase, cfg.check, cfg.seed,
                                  workers=ex.workers)
    return PscResult(problem, source, segment.variable, coord, e, center, minus, plus, sens,
                     ps.reference, stats, check, segment, found)


def _run_stratified(cfg: Config, problem, source, model, segment, e, eps, ex, found,
                    checkpoint_for: Path | None = None, fresh: bool = False):
    """``sampling = "stratified"``: the points of A chosen round by round by
    :func:`analysis.stratified.stratified_sensitivity`, each round one batch of phases,
    checkpointed beside ``checkpoint_for`` (:func:`round_path`: a round's points follow from
    the config and the rounds before it, so a resumed run asks for the same ones); the budget
    defaults to the cost of the uniform grid."""
    from ..analysis.sensitivity import two_point_sensitivity
    from ..analysis.stratified import as_sensitivity, stratified_sensitivity

    ps = cfg.psc
    m = len(eps)
    budget = ps.budget or segment.num * (1 + 2 * m)
    seen = {"coord": [], "center": [], "minus": [], "plus": []}
    rounds = []

    resolved = json.loads(resolved_json(cfg))

    def phase_pairs(coord):
        _, x = segment_points(segment, model, coord)
        k = len(rounds)
        where = round_path(checkpoint_for, k) if checkpoint_for is not None else None
        res, stats = run_phases(problem, neighbour_batch(x, e, eps), **ex.chunked(),
                                checkpoint_for=where,
                                resolved={**resolved, "stratified_round": k}, fresh=fresh,
                                label=f"{cfg.name} (round {k + 1})")
        c, lo, hi = split_phases(res.phase, len(coord), m)
        for k, v in zip(("coord", "center", "minus", "plus"), (coord, c, lo, hi)):
            seen[k].append(v)
        rounds.append(stats)
        return two_point_sensitivity(c, lo, hi)

    def center_phase(coord):
        xs = np.concatenate(seen["coord"])
        order = np.argsort(xs)
        idx = order[np.searchsorted(xs[order], coord)]
        return np.concatenate(seen["center"])[idx]

    fit_range, region = fit_settings(ps.fit_range, ps.fit_tolerance)
    resolvable = resolvable_at(cfg, segment_points(segment, model)[1], model=model)
    strat = stratified_sensitivity(phase_pairs, (segment.start, segment.stop), eps, budget,
                                   seed=cfg.seed, center_phase=center_phase,
                                   fit_range=fit_range, region=region, n_boot=ps.bootstrap,
                                   resolvable=resolvable)
    coord = np.concatenate(seen["coord"])
    order = np.argsort(coord)
    center = np.concatenate(seen["center"])[order]
    require_basin(center)
    minus = np.concatenate(seen["minus"])[order]
    plus = np.concatenate(seen["plus"])[order]
    sens = as_sensitivity(strat, delta_theta=ps.delta_theta, region=region, fit_range=fit_range)
    n = sum(r.n_items for r in rounds)
    wall = sum(r.wall_s for r in rounds)
    stats = replace(rounds[-1], n_items=n, chunks_total=sum(r.chunks_total for r in rounds),
                    chunks_computed=sum(r.chunks_computed for r in rounds),
                    chunks_resumed=sum(r.chunks_resumed for r in rounds),
                    wall_s=wall, lanes=tuple(sorted(set().union(*(r.lanes for r in rounds)))),
                    summary=f"{n} phases in {len(rounds)} stratified rounds, "
                                         f"{wall:.1f} s")
    return PscResult(problem, source, segment.variable, coord[order], e, center, minus, plus,
                     sens, ps.reference, stats, None, segment, found)
