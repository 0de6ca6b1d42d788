"""The result files of `fractaliso prc`, finite and infinitesimal (the HDF5 contract of
:mod:`.hdf5`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .hdf5 import write_result
from .results import _check_group, _cycle_group, base_attrs, nan_if_none, problem_attrs


def write_prc(path: Path, res, *, config_text: str, config_json: str,
              profile: str | None) -> Path:
    """Datasets ``z`` and ``phase`` (amplitude, theta), ``status``, ``states`` (theta,
    variable) on the cycle, ``box_columns``/``box_counts``; the close-up as ``z_closeup`` etc.
    on ``theta_closeup``; attributes ``box_dimension`` (per amplitude), ``one_plus_beta``,
    ``check_error`` (max |Θ(x^γ(θ)) − θ|)."""
    pb = res.problem
    attrs = base_attrs("prc", config_text, config_json, profile, pb.model.name)
    attrs.update(problem_attrs(pb, res.stats))
    full = res.full
    attrs.update({
        "prc_kind": "finite", "omega0_source": res.omega0_source, "direction": res.direction,
        "direction_label": res.direction_label, "amplitudes": res.amplitudes,
        "reference": res.reference_kind, "check_error": res.check_error,
        "n_points": len(full.theta), "n_failed": int(np.count_nonzero(full.status)),
        "box_dimension": np.array([nan_if_none(b.dimension if b else None) for b in full.box]),
        "box_dimension_stderr": np.array([nan_if_none(b.stderr if b else None) for b in full.box]),
        "beta": nan_if_none(res.beta), "beta_source": res.beta_source,
        "one_plus_beta": nan_if_none(None if res.beta is None else 1.0 + res.beta),
        "warnings": "; ".join(res.warnings), "summary": res.stats.summary,
    })
    coords = {"amplitude": res.amplitudes, "theta": full.theta,
              "variable": np.arange(pb.model.dim), "check_theta": res.check_theta}
    data = {"z": (("amplitude", "theta"), full.z), "phase": (("amplitude", "theta"), full.phase),
            "status": (("amplitude", "theta"), full.status),
            "reference_phase": (("theta",), full.reference),
            "states": (("theta", "variable"), full.states),
            "check_phase": (("check_theta",), res.check_phase)}
    if full.box and full.box[0] is not None:
        coords["box_columns"] = full.box[0].columns
        counts = np.array([b.counts if b is not None else np.full(len(full.box[0].columns),
                                                                  np.nan) for b in full.box])
        data["box_counts"] = (("amplitude", "box_columns"), counts)
    if res.closeup is not None:
        c = res.closeup
        coords["theta_closeup"] = c.theta
        data.update({"z_closeup": (("amplitude", "theta_closeup"), c.z),
                     "phase_closeup": (("amplitude", "theta_closeup"), c.phase),
                     "status_closeup": (("amplitude", "theta_closeup"), c.status),
                     "reference_phase_closeup": (("theta_closeup",), c.reference),
                     "states_closeup": (("theta_closeup", "variable"), c.states)})
        attrs["closeup_window"] = np.array(c.window)
        attrs["box_dimension_closeup"] = np.array([nan_if_none(b.dimension if b else None)
                                                   for b in c.box])
    if res.horizon_used is not None:
        attrs["adaptive"] = int(pb.adaptive)
        attrs["n_settled"] = int(np.count_nonzero(res.converged == 1))
        attrs["horizon_used_median"] = float(np.nanmedian(res.horizon_used))
        attrs["horizon_used_max"] = float(np.nanmax(res.horizon_used))
    groups, gattrs, gcoords = {}, {}, {}
    groups["cycle"], gattrs["cycle"], gcoords["cycle"] = _cycle_group(res.cycle,
                                                                      pb.model.variables)
    if res.check is not None:
        groups["convergence_check"], gattrs["convergence_check"] = _check_group(res.check)
    return write_result(path, attrs=attrs, coords=coords, data=data, groups=groups,
                        group_attrs=gattrs, group_coords=gcoords)


IPRC_MEANINGS = {
    "states": ("state on the cycle at phase θ", "model units"),
    "status": ("integration status of the gradient's Fourier averages", "1"),
}
"""What ``states`` and ``status`` mean in an infinitesimal PRC file."""


def write_iprc(path: Path, res, *, config_text: str, config_json: str,
               profile: str | None) -> Path:
    """An infinitesimal PRC (``prc_kind`` = "infinitesimal"): datasets ``theta``, ``states``
    (theta, variable), ``iprc_adjoint`` and ``iprc_gradient`` (theta, variable), ``status``
    of the gradient, ``monodromy``; attributes ``max_difference`` (max |a − b| over θ and
    components), ``adjoint_correction`` (largest |ω0 / (Z · F) − 1| removed), ``adjoint_closure``
    and ``adjoint_trivial_error``, ``gradient_transient`` (|μ_2|^(t_window / T0)); with a
    direction, ``finite_scaled`` Z_e/|e| (amplitude, theta), ``finite_errors`` (amplitude) and
    the attribute ``finite_order``."""
    pb = res.problem
    attrs = base_attrs("prc", config_text, config_json, profile, pb.model.name)
    attrs.update({
        "prc_kind": "infinitesimal", "omega0": pb.omega0, "omega0_source": res.omega0_source,
        "omega0_paper": pb.model.omega0_paper, "observable": pb.observable.text,
        "horizon": pb.horizon, "window": pb.window, "window_start": pb.window_start,
        "method": pb.integrator.method, "rtol": pb.integrator.rtol, "atol": pb.integrator.atol,
        "lanes": str(pb.lanes), "variables": ",".join(pb.model.variables),
        "parameters": ",".join(f"{k}={v!r}" for k, v in zip(pb.model.parameters, pb.params)),
        "cycle_omega0": res.cycle.omega0, "period": res.cycle.period,
        "n_points": len(res.theta), "n_failed": int(np.count_nonzero(res.gradient.status)),
        "max_difference": res.max_difference,
        "adjoint_correction": res.adjoint.correction,
        "adjoint_closure": res.adjoint.closure,
        "adjoint_trivial_error": res.adjoint.trivial_error,
        "gradient_transient": res.transient,
        "seconds_adjoint": float(res.seconds.get("adjoint", np.nan)),
        "seconds_gradient": float(res.seconds.get("gradient", np.nan)),
        "warnings": "; ".join(res.warnings),
    })
    n = pb.model.dim
    coords = {"theta": res.theta, "variable": np.arange(n), "column": np.arange(n)}
    data = {"states": (("theta", "variable"), res.states),
            "iprc_adjoint": (("theta", "variable"), res.adjoint.z),
            "iprc_gradient": (("theta", "variable"), res.gradient.z),
            "status": (("theta",), res.gradient.status),
            "monodromy": (("variable", "column"), res.adjoint.monodromy)}
    if res.finite is not None:
        fin = res.finite
        coords["amplitude"] = fin.amplitudes
        data["finite_scaled"] = (("amplitude", "theta"), fin.scaled)
        data["finite_errors"] = (("amplitude",), fin.errors)
        attrs.update({"finite_order": fin.order, "direction": fin.direction,
                      "direction_label": fin.label,
                      "seconds_finite": float(res.seconds.get("finite", np.nan))})
    groups, gattrs, gcoords = {}, {}, {}
    groups["cycle"], gattrs["cycle"], gcoords["cycle"] = _cycle_group(res.cycle,
                                                                      pb.model.variables)
    write_result(path, attrs=attrs, coords=coords, data=data, groups=groups,
                 group_attrs=gattrs, group_coords=gcoords, meanings=IPRC_MEANINGS)
    return path
