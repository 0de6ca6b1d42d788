"""Result files of `study` (β at several settings) and `place` (proposed sets A)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .hdf5 import write_result
from .results import base_attrs


def placement_members(found) -> tuple[dict, dict]:
    """A placement as datasets and attributes (also embedded in psc/study files)."""
    names = list(found.coords)
    coords = {n: found.coords[n] for n in names}
    data = {"phase": (tuple(names), found.theta),
            "high_variation": (tuple(names), found.mask.astype(np.int8))}
    attrs = {"proposals": json.dumps([{"variable": p.variable, "start": p.start,
                                       "stop": p.stop, "fixed": p.fixed,
                                       "density": p.density} for p in found.proposals]),
             "proposals_text": "\n".join(f"{k}. {p.describe()}"
                                         for k, p in enumerate(found.proposals, 1))}
    return coords, data, attrs


def write_placement(path: Path, found, *, config_text: str, config_json: str,
                    profile: str | None) -> Path:
    """Datasets ``phase`` and ``high_variation`` on the coarse grid; attribute ``proposals``
    (JSON list of segments, best first, with their density near the set)."""
    pb = found.problem
    attrs = base_attrs("place", config_text, config_json, profile, pb.model.name)
    coords, data, extra = placement_members(found)
    attrs.update(extra)
    attrs.update({"omega0": pb.omega0, "horizon": pb.horizon, "summary": found.stats.summary})
    return write_result(path, attrs=attrs, coords=coords, data=data)


def write_study(path: Path, res, *, config_text: str, config_json: str,
                profile: str | None) -> Path:
    """Datasets per level (dimension ``level``): setting, beta, beta_stderr (bootstrap),
    beta_subset_stderr (interleaved subsets of A), alpha_mdelta, n_valid, wall_s, nfev, and
    mean_f (level, epsilon); attributes kind, verdict, verdict_text, labels, how."""
    pb = res.problem
    attrs = base_attrs("study", config_text, config_json, profile, pb.model.name)
    lv = res.levels
    eps = lv[0].sensitivity.epsilon
    attrs.update({
        "kind": res.kind, "verdict": res.verdict.status, "verdict_text": res.verdict.text,
        "labels": json.dumps([x.label for x in lv]), "how": json.dumps([x.how for x in lv]),
        "omega0": pb.omega0, "omega0_source": res.omega0_source,
        "method": pb.integrator.method if pb.model.kind == "ode" else "map",
        "window": pb.window, "wall_s": res.wall_s, "notes": "; ".join(res.notes),
        "spread": json.dumps(res.spread),
        "horizon_summary": json.dumps(res.horizon),
        "tail_warnings": json.dumps([x.sensitivity.tails.warnings if x.sensitivity.tails
                                     else [] for x in lv]),
    })
    if res.kind != "horizon":
        attrs["horizon"] = pb.horizon
    if res.kind != "rtol":
        attrs["rtol"] = pb.integrator.rtol
    if res.reference_beta is not None:
        attrs["beta_paper"] = res.reference_beta
    if any(x.segment is not None for x in lv):
        attrs["segments"] = json.dumps([x.segment.model_dump(mode="json") if x.segment
                                        else None for x in lv])

    def per(fn, dtype=float):
        return (("level",), np.array([fn(x) for x in lv], dtype=dtype))

    data = {
        "setting": per(lambda x: x.setting),
        "beta": per(lambda x: x.sensitivity.beta),
        "beta_stderr": per(lambda x: x.sensitivity.fit.stderr),
        "beta_subset_stderr": per(lambda x: x.sensitivity.tails.alpha_subset_stderr
                                  if x.sensitivity.tails else np.nan),
        "alpha_mdelta": per(lambda x: x.sensitivity.fits_mdelta[0].slope),
        "fit_lo": per(lambda x: x.sensitivity.fit.eps_range[0]),
        "fit_hi": per(lambda x: x.sensitivity.fit.eps_range[1]),
        "n_valid": per(lambda x: x.sensitivity.n_valid, np.int64),
        "wall_s": per(lambda x: x.wall_s),
        "nfev": per(lambda x: x.nfev, np.int64),
        "mean_f": (("level", "epsilon"), np.array([x.sensitivity.mean_f for x in lv])),
        "top10_share": (("level", "epsilon"),
                        np.array([x.sensitivity.tails.top10_share for x in lv])),
        "n_effective": (("level", "epsilon"),
                        np.array([x.sensitivity.tails.n_effective for x in lv])),
    }
    coords = {"level": np.arange(len(lv)), "epsilon": eps}
    groups, gattrs = {}, {}
    if res.placement is not None:
        pc, pd, pa = placement_members(res.placement)
        groups["placement"] = {**{k: v for k, v in pc.items()},
                               **{k: v for k, (_, v) in pd.items()}}
        gattrs["placement"] = pa
    return write_result(path, attrs=attrs, coords=coords, data=data, groups=groups,
                        group_attrs=gattrs)
