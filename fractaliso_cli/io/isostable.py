"""The result file of `fractaliso isostable`: the phase result's members plus ψ (the HDF5
contract of :mod:`.hdf5`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .hdf5 import read_attrs, read_datasets, write_result
from .results import base_attrs, phase_members

ISOSTABLE_DATA = ("psi", "psi_early", "psi_error", "psi_time", "psi_status")


def write_isostable(path: Path, res, *, config_text: str, config_json: str,
                    profile: str | None) -> Path:
    """Datasets ``psi``, ``psi_early``, ``psi_error``, ``psi_time``, ``psi_status`` on the
    grid beside the phase result's (``phase``, ``status``, ...); ``theta``, ``cycle_states``
    and ``isostable_response`` w(θ) = ∇ψ on the cycle (theta, variable), ``slow_vector``
    v(0); attributes ``eigenvalue`` λ, ``multiplier`` μ, ``eigenvalue_trajectories`` and
    ``eigenvalue_points``, ``sample_step`` k T0, ``sample_substeps``, ``sample_ratio`` μ^k,
    ``extrapolation_distance``, ``closure``, ``interpolation_error``."""
    ph = res.phase
    attrs = base_attrs("isostable", config_text, config_json, profile, ph.problem.model.name)
    members = phase_members(ph)
    attrs.update(members.pop("attrs"))
    ok = np.isfinite(res.psi)
    attrs.update({
        "eigenvalue": res.eigenvalue, "multiplier": res.mode.multiplier,
        "eigenvalue_trajectories": res.eigenvalue_trajectories,
        "eigenvalue_points": res.eigenvalue_points,
        "eigenvalue_difference": res.eigenvalue_difference,
        "sample_step": res.ladder.step, "sample_substeps": res.ladder.substeps,
        "sample_ratio": res.ladder.ratio,
        "extrapolation_distance": res.ladder.distance, "closure": res.closure,
        "interpolation_error": res.interpolation_error,
        "psi_points": int(ok.sum()),
        "psi_error_max": float(np.max(res.psi_error[ok])) if ok.any() else np.nan,
        "warnings": "; ".join(res.warnings),
        **{f"seconds_{k}": float(v) for k, v in res.seconds.items()},
    })
    dims = tuple(ph.coords)
    coords, data = members.pop("coords"), members.pop("data")
    coords.update({"theta": res.theta, "variable": np.arange(ph.problem.model.dim)})
    data.update({"psi": (dims, res.psi), "psi_early": (dims, res.psi_early),
                 "psi_error": (dims, res.psi_error), "psi_time": (dims, res.psi_time),
                 "psi_status": (dims, res.status),
                 "cycle_states": (("theta", "variable"), res.cycle_points),
                 "isostable_response": (("theta", "variable"), res.left),
                 "slow_vector": (("variable",), res.mode.right)})
    return write_result(path, attrs=attrs, coords=coords, data=data, **members, fixed=ph.fixed)


def read_isostable(path: Path, model):
    """An isostable result file back as an IsostableResult of ``model`` (for redrawing)."""
    from ..analysis.isostable import Ladder, SlowMode
    from ..results import IsostableResult
    from .results import read_phase

    a = read_attrs(path)
    d = read_datasets(path, *ISOSTABLE_DATA, "theta", "cycle_states", "isostable_response",
                      "slow_vector")
    left = d["isostable_response"]
    mode = SlowMode(float(a["multiplier"]), float(a["eigenvalue"]), d["slow_vector"], left[0])
    warnings = [w for w in str(a.get("warnings", "")).split("; ") if w]
    lad = Ladder(float(a["sample_step"]), int(a["sample_substeps"]), float(a["sample_ratio"]),
                 float(a["extrapolation_distance"]))
    return IsostableResult(read_phase(path, model), mode, lad, d["psi"], d["psi_early"],
                           d["psi_error"], d["psi_time"], d["psi_status"], d["theta"],
                           d["cycle_states"], left, float(a["eigenvalue_trajectories"]),
                           int(a["eigenvalue_points"]), float(a["closure"]),
                           float(a["interpolation_error"]), warnings)
