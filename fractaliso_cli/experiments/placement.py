"""Automatic placement of the set A (Sec. IV): a coarse phase field, then ranked segments.

``psc`` with ``segment = "auto"`` and the ``segments`` study with ``auto_segments`` call this
before sampling; the ``place`` command shows the proposals without running psc.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..analysis.placement import SegmentProposal, propose_segments
from ..config import Config, ConfigError, SegmentSpec, resolved_json
from ..execution.phases import run_phases
from ..results import PlacementResult
from .common import execution_of, grid_points, phase_problem, resolve_model


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> PlacementResult:
    pl = cfg.psc.placement
    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params)
    coords, x0 = grid_points(cfg, model, pl.grid)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    res, stats = run_phases(problem, x0, **ex.chunked(),
                            checkpoint_for=checkpoint_for,
                            resolved={"placement": json.loads(resolved_json(cfg))},
                            fresh=fresh,
                            label=f"{cfg.name} placement")
    theta = res.phase.reshape([len(c) for c in coords.values()])
    if not np.any(np.isfinite(theta)):
        raise ConfigError("psc.placement.grid", "every point of the coarse grid is outside the "
                          "basin of the cycle (all phases NaN): move the grid")
    auto = cfg.study.auto_segments if cfg.study is not None else 0
    needed = max(pl.rank, auto)
    proposals, mask = propose_segments(coords, theta, length=pl.length,
                                       delta_theta=pl.delta_theta, radius=pl.radius,
                                       variable=pl.variable,
                                       count=max(pl.candidates, needed))
    if proposals and len(proposals) < needed:
        field = "psc.placement.rank" if pl.rank > len(proposals) else "study.auto_segments"
        raise ConfigError(field, f"the coarse grid gives only {len(proposals)} separate "
                          f"proposals, fewer than the {needed} asked for: lower it or refine "
                          "the grid")
    if not proposals or proposals[0].density == 0.0:
        raise ConfigError("psc.placement.grid", "the coarse phase field has no high-variation "
                          "set (no neighbouring phases differ by more than delta_theta): refine "
                          "the grid, move it, or lower psc.placement.delta_theta")
    return PlacementResult(problem, coords, theta, mask, proposals, stats)


def chosen_segment(found: PlacementResult, cfg: Config) -> SegmentSpec:
    """The segment psc uses: the proposal of rank psc.placement.rank."""
    return segment_of(found.proposals[cfg.psc.placement.rank - 1], cfg)


def segment_of(proposal: SegmentProposal, cfg: Config) -> SegmentSpec:
    """The SegmentSpec of a proposal: the placement grid's fixed values plus the proposal's."""
    pl = cfg.psc.placement
    return SegmentSpec(variable=proposal.variable, start=proposal.start, stop=proposal.stop,
                       num=pl.num, fixed={**pl.grid.fixed, **proposal.fixed})
