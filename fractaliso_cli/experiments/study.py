"""`fractaliso study`: β at several settings, with a verdict (Sec. IV and V).

- ``horizon``: β at increasing T.  Each level continues the stored trajectories of the one
  before from their end states (time, state, step size and the Fourier quadrature so far), so
  the whole study costs one integration to the largest T.  For the last-period window the new
  window starts after the old horizon, so nothing else is needed; a level whose window would
  start before the previous horizon is integrated from t = 0 instead.  Maps restart each level.
- ``rtol``: β at decreasing integration tolerances (each level from t = 0).
- ``sample_size``: β at nested n_pt: the finest level is ``linspace(start, stop, n_max)`` (the
  grid of a psc run with that n_pt), each coarser one every (n_max / n)-th point of it, so a
  level integrates only the points it adds; with ``study.reuse`` the phases come from a psc
  result of the same problem instead (experiments/reuse.py).
- ``segments``: β on several sets A, given or placed automatically, for the paper's claim that
  β does not depend on A (Sec. IV).

Finished levels are kept in ``.<name>.study.h5.levels/``: re-running with more settings
reuses them (for ``sample_size``, while the largest size, which fixes the grid, is the same),
an interrupted level resumes from its finished chunks.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..analysis.phase import PhaseProblem
from ..analysis.study import (
    drift_verdict,
    invariance_verdict,
    nested_size_study,
    size_grid,
)
from ..config import Config, SegmentSpec, resolved_json
from ..execution.checkpoint import LevelStore
from ..execution.phases import continuation_of, run_continued, run_phases
from ..integrate.api import FourierContinuation
from ..results import StudyLevel, StudyResult
from . import placement, reuse
from .common import execution_of, phase_problem, resolve_model
from .psc import (
    direction_vector,
    estimate,
    neighbour_batch,
    require_basin,
    segment_points,
    split_phases,
)

TWO_PI = 2.0 * np.pi


def _store_identity(cfg: Config) -> dict:
    """What determines a level's phases: the model, the phase and cycle settings (ω0), ε and
    e, and the set A (or how it is placed).  The study's list of settings, the fit and the
    plots are left out, so levels stay valid when the list grows or the fit is changed."""
    resolved = json.loads(resolved_json(cfg))
    ps = resolved["psc"]
    psc = {k: ps[k] for k in ("direction", "epsilon", "segment", "placement")}
    if cfg.study.kind == "segments":  # each level records its own set A
        psc.pop("segment")
    study = {"kind": cfg.study.kind}
    if cfg.study.kind == "sample_size" and isinstance(psc["segment"], dict):
        # the grid is linspace(start, stop, n_max), whatever psc.segment.num says
        psc["segment"] = {k: v for k, v in psc["segment"].items() if k != "num"}
        study["grid"] = "linspace"
    return {"model": resolved["model"], "phase": resolved["phase"],
            "cycle": resolved["cycle"], "psc": psc, "study": study}


def _run_options(cfg: Config, workers, scheduler, progress, label) -> dict:
    return {**execution_of(cfg.execution, workers, scheduler, progress).chunked(), "label": label}


def _level_phases(store: LevelStore, key: str, problem: PhaseProblem, batch: np.ndarray,
                  identity: dict, options: dict, fresh: bool) -> tuple[np.ndarray, float, int,
                                                                       bool]:
    """Θ of ``batch`` for one level: from the store, or computed and stored."""
    stored = store.load(key)
    if stored is not None:
        return (stored["phase"], float(stored.get("wall_s", 0.0)), int(stored["nfev"].sum()),
                True)
    res, stats = run_phases(problem, batch, checkpoint_for=store.level_path(key),
                            resolved={**identity, "level": key}, fresh=fresh, **options)
    store.save(key, {"phase": res.phase, "status": res.status, "nfev": res.nfev,
                     "wall_s": np.array(stats.wall_s)})
    return res.phase, stats.wall_s, int(res.nfev.sum()), False


def _horizon_levels(cfg, model, problem, store, identity, options, fresh, x, e, eps):
    batch = neighbour_batch(x, e, eps)
    n, m = len(x), len(eps)
    levels = []
    prev, prev_t = None, 0.0
    base = replace(problem, adaptive=False)
    for T in cfg.study.horizons:
        pb = replace(base, horizon=float(T))
        key = f"T{float(T)!r}"
        if model.kind == "map":
            phase, wall, nfev, reused = _level_phases(store, key, pb, batch, identity, options,
                                                      fresh)
            how = "reused" if reused else "from t = 0 (maps are not continued)"
        else:
            stored = store.load(key)
            if stored is not None:
                arrays, how = stored, "reused"
                wall, nfev = float(stored.get("wall_s", 0.0)), int(stored.get("nfev_level", 0))
            else:
                w = pb.window_start
                if prev is not None and (pb.window == "full" or w >= prev_t):
                    start = prev
                    if pb.window != "full":
                        start = FourierContinuation(prev.t, prev.state, prev.h,
                                                    np.zeros_like(prev.acc), prev.status,
                                                    prev.nfev)
                    how = f"continued from T = {prev_t:g}"
                else:
                    start = FourierContinuation.start(batch, pb.integrator.first_step)
                    how = "from t = 0" if prev is None else \
                        f"from t = 0 (its window starts before T = {prev_t:g})"
                before = int(start.nfev.sum())
                # The chunks of an unfinished level are kept per starting point, so a study
                # whose list grew (a new level in between) does not trip over them.
                source = f"{key}-from{prev_t!r}" if how.startswith("continued") else \
                    f"{key}-from0"
                arrays, stats = run_continued(pb, start, T, w,
                                              checkpoint_for=store.level_path(source),
                                              resolved={**identity, "level": source},
                                              fresh=fresh, **options)
                wall, nfev = stats.wall_s, int(arrays["nfev"].sum()) - before
                store.save(key, {**arrays, "wall_s": np.array(wall),
                                 "nfev_level": np.array(nfev)}, checkpoint=source)
            prev, prev_t = continuation_of(arrays), float(T)
            phase = arrays["phase"]
        center, minus, plus = split_phases(phase, n, m)
        require_basin(center)
        levels.append(StudyLevel(f"T = {T:g}", float(T), estimate(cfg, center, minus, plus, eps),
                                 wall, nfev, how))
    return levels


def _rtol_levels(cfg, model, problem, store, identity, options, fresh, x, e, eps):
    batch = neighbour_batch(x, e, eps)
    levels = []
    for rtol in cfg.study.rtols:
        pb = replace(problem, integrator=replace(problem.integrator, rtol=float(rtol)))
        phase, wall, nfev, reused = _level_phases(store, f"rtol{float(rtol)!r}", pb, batch,
                                                  identity, options, fresh)
        center, minus, plus = split_phases(phase, len(x), len(eps))
        require_basin(center)
        levels.append(StudyLevel(f"rtol = {rtol:g}", float(rtol),
                                 estimate(cfg, center, minus, plus, eps), wall, nfev,
                                 "reused" if reused else "from t = 0"))
    return levels


def _size_key(sizes, k: int) -> str:
    """The store key of level k: the points it adds to the levels before it, every
    (n_finest / n_k)-th of ``linspace(start, stop, n_finest)``; the same for a study re-run with
    the same finest size."""
    before = ".".join(str(n) for n in sizes[:k]) or "0"
    return f"lin{sizes[-1]}-n{sizes[k]}-minus{before}"


def _size_levels(cfg, model, problem, store, identity, options, fresh, e, eps, stored=None):
    """β at each n_pt; a level whose points ``stored`` (a psc result's phases) holds takes them
    from it instead of integrating them."""
    seg = cfg.psc.segment
    sizes = cfg.study.sizes
    coord, x = segment_points(seg, model, size_grid(seg.start, seg.stop, sizes[-1]))
    m = len(eps)
    cost = {}

    def phases_of(idx):
        k = len(cost)
        rows = stored.rows_of(coord[idx]) if stored is not None else None
        if rows is not None and store.load(_size_key(sizes, k)) is None:
            cost[k] = (0.0, 0, f"reused from {stored.path}")
            center, minus, plus = stored.take(rows)
        else:
            phase, wall, nfev, reused = _level_phases(store, _size_key(sizes, k), problem,
                                                      neighbour_batch(x[idx], e, eps),
                                                      identity, options, fresh)
            cost[k] = (wall, nfev, "reused" if reused else f"{len(idx)} new points")
            center, minus, plus = split_phases(phase, len(idx), m)
        if k == 0:
            require_basin(center)
        return center, minus, plus

    levels = []
    for k, (n, sens, _) in enumerate(nested_size_study(
            phases_of, sizes, lambda c, lo, hi: estimate(cfg, c, lo, hi, eps))):
        wall, nfev, how = cost[k]
        levels.append(StudyLevel(f"n_pt = {n}", float(n), sens, wall, nfev, how))
    return levels


def _segment_key(seg: SegmentSpec) -> str:
    text = json.dumps(seg.model_dump(mode="json"), sort_keys=True)
    return "A-" + hashlib.sha256(text.encode()).hexdigest()[:12]


def _segment_levels(cfg, model, problem, store, identity, options, fresh, e, eps, found):
    segments = list(cfg.study.segments)
    if found is not None:
        segments += [placement.segment_of(p, cfg) for p in
                     found.proposals[:cfg.study.auto_segments]]
    levels = []
    for k, seg in enumerate(segments, start=1):
        coord, x = segment_points(seg, model)
        phase, wall, nfev, reused = _level_phases(store, _segment_key(seg), problem,
                                                  neighbour_batch(x, e, eps), identity,
                                                  options, fresh)
        center, minus, plus = split_phases(phase, len(x), len(eps))
        require_basin(center, f"study.segments.{k - 1}" if k <= len(cfg.study.segments)
                      else "psc.placement")
        fixed = ", ".join(f"{v} = {val:g}" for v, val in seg.fixed.items())
        placed = " (placed)" if k > len(cfg.study.segments) else ""
        levels.append(StudyLevel(f"A{k}{placed}: {seg.variable} in [{seg.start:g}, "
                                 f"{seg.stop:g}] at {fixed}", float(k),
                                 estimate(cfg, center, minus, plus, eps, x), wall, nfev,
                                 "reused" if reused else "computed", seg))
    return levels


def run(cfg: Config, *, result_path: Path, workers: int | None = None,
        scheduler: str | None = None, fresh: bool = False, progress: bool = True,
        out: Path | None = None, config_dir: Path | None = None,
        notify: Callable[[str], None] | None = None) -> StudyResult:
    """The study of ``cfg``; ``study.reuse`` is looked for in ``out``, then ``config_dir``,
    and ``notify`` gets the one line saying why it is not used."""
    t0 = time.perf_counter()
    st = cfg.study
    model, params = resolve_model(cfg)
    problem, source = phase_problem(cfg, model, params)
    identity = _store_identity(cfg)
    store = LevelStore.open(result_path, identity, fresh=fresh)
    options = _run_options(cfg, workers, scheduler, progress, cfg.name)
    e = direction_vector(model, cfg.psc.direction)
    eps = np.asarray(cfg.psc.epsilons, dtype=float)
    found = None
    placed = st.auto_segments > 0 if st.kind == "segments" else cfg.psc.segment == "auto"
    if placed:
        found = placement.run(cfg, workers=workers, scheduler=scheduler,
                              checkpoint_for=store.level_path("placement"), fresh=fresh,
                              progress=progress)
    if st.kind in ("horizon", "rtol"):
        seg = placement.chosen_segment(found, cfg) if found else cfg.psc.segment
        _, x = segment_points(seg, model)
        levels = (_horizon_levels if st.kind == "horizon" else _rtol_levels)(
            cfg, model, problem, store, identity, options, fresh, x, e, eps)
        name = "T" if st.kind == "horizon" else "rtol"
    elif st.kind == "sample_size":
        stored, why = reuse.load(cfg, problem.omega0, source, out, config_dir)
        if why and notify is not None:
            notify(why)
        levels = _size_levels(cfg, model, problem, store, identity, options, fresh, e, eps,
                              stored)
        name = "n_pt"
    else:
        levels = _segment_levels(cfg, model, problem, store, identity, options, fresh, e, eps,
                                 found)
        name = "A"
    betas = [lv.sensitivity.beta for lv in levels]
    errors = [lv.sensitivity.fit.stderr for lv in levels]
    spread = {}
    if st.kind == "segments":
        verdict, spread = invariance_verdict(betas, errors, sigma=st.sigma)
    else:
        verdict = drift_verdict([lv.setting for lv in levels], betas, errors, name=name,
                                sigma=st.sigma)
    summary = {}
    if st.kind == "horizon":
        summary = horizon_summary([lv.setting for lv in levels], betas, errors,
                                 [(store.load(f"T{float(T)!r}") or {}).get("phase")
                                  for T in st.horizons])
    notes = []
    if st.kind == "horizon" and problem.adaptive:
        notes.append("phase.adaptive is ignored: a horizon study integrates every point to each "
                     "fixed T")
    return StudyResult(st.kind, problem, source, levels, verdict, spread, cfg.psc.reference,
                       time.perf_counter() - t0, found, notes, summary)


MOVING_TOLS = (1e-3, 1e-1)  # rad: a phase still moving by more than this between horizons


def horizon_summary(settings, betas, errors, phases) -> dict:
    """β∞ of β(T) = β∞ − c T^(−p) (analysis.horizon), and per horizon the fraction of all
    phases of the batch (points and neighbours) that still move by more than each of
    ``MOVING_TOLS`` by the next horizon; stored in the study result's ``horizon``."""
    from ..analysis.horizon import extrapolate_beta, moving_fractions

    out: dict = {}
    try:
        out["extrapolation"] = extrapolate_beta(settings, betas, errors).as_dict()
    except ValueError as exc:
        out["extrapolation"] = {"error": str(exc)}
    if all(ph is not None for ph in phases) and len(phases) > 1:
        out["moving_tol"] = list(MOVING_TOLS)
        out["moving_fraction"] = [moving_fractions(phases, tol).tolist() for tol in MOVING_TOLS]
    return out
