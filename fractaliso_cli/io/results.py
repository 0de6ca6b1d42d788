"""Per-command result files built on the HDF5 contract."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..analysis.cycle import CycleResult
from ..results import PhaseResult
from .hdf5 import read_fixed, write_result
from .provenance import provenance


def _cycle_group(cycle: CycleResult, variables) -> tuple[dict, dict, dict]:
    """The cycle as a group (members, attributes, coordinates): its points along ``time``
    from its phase-0 point (t = θ/ω0), each variable's range (``bound`` 0: min, 1: max)."""
    coords = {"time": np.asarray(cycle.phases) / cycle.omega0,
              "variable": np.arange(len(variables)), "bound": np.arange(2)}
    members = {"phases": (("time",), cycle.phases), "points": (("time", "variable"), cycle.points),
               "ranges": (("variable", "bound"), cycle.ranges),
               "point": (("variable",), cycle.point)}
    attrs = {"period": cycle.period, "omega0": cycle.omega0,
             "phase_of_point": cycle.phase_of_point, "returns": cycle.returns,
             "return_error": cycle.return_error, "variables": ",".join(variables)}
    return members, attrs, coords


def _check_group(check) -> tuple[dict, dict]:
    members = {"indices": check.indices, "reference_phase": check.reference,
               "change": check.change}
    attrs = {"rtol": check.rtol, "horizon": check.horizon, "threshold": check.threshold,
             "common_shift": check.shift,
             "fraction_failed": check.fraction_failed, "max_change": check.max_change,
             "median_change": check.median_change, "max_fraction": check.max_fraction,
             "passed": int(check.passed), "summary": check.summary()}
    return members, attrs


def problem_attrs(pb, stats) -> dict:
    return {"omega0": pb.omega0, "omega0_paper": pb.model.omega0_paper,
            "observable": pb.observable.text, "horizon": pb.horizon,
            "window": pb.window, "window_start": pb.window_start,
            "method": pb.integrator.method if pb.model.kind == "ode" else "map",
            "rtol": pb.integrator.rtol, "atol": pb.integrator.atol, "lanes": lanes_attr(stats),
            "variables": ",".join(pb.model.variables),
            "parameters": ",".join(f"{k}={v!r}" for k, v in zip(pb.model.parameters,
                                                                 pb.params))}


def nan_if_none(v):
    return np.nan if v is None else float(v)


def lanes_attr(stats) -> str:
    """Which kernels integrated the rows, as the chunks reported them: the lane count ("1":
    one trajectory at a time), or the counts joined by commas when chunks differed (a
    one-row chunk, a worker on another CPU, chunks run on one lane while the lane kernels
    compiled); the same numbers either way.  "none" when no
    row was integrated here (every chunk from a checkpoint written before counts were
    kept)."""
    return ",".join(str(v) for v in stats.lanes) or "none"


def base_attrs(command: str, config_text: str, config_json: str, profile: str | None,
               model_name: str) -> dict:
    return {"config": config_text, "config_resolved": config_json,
            "profile": profile or "default", "model": model_name, **provenance(command)}


def write_phase(path: Path, res: PhaseResult, *, config_text: str, config_json: str,
                profile: str | None) -> Path:
    attrs = base_attrs("phase", config_text, config_json, profile, res.problem.model.name)
    members = phase_members(res)
    attrs.update(members.pop("attrs"))
    return write_result(path, attrs=attrs, **members, fixed=res.fixed)


def phase_members(res: PhaseResult) -> dict:
    """What a phase result writes (``attrs`` without the provenance, ``coords``, ``data``,
    ``groups``, ``group_attrs``, ``group_coords`` as :func:`~.hdf5.write_result` takes them);
    the isostable result writes them too."""
    pb = res.problem
    attrs = {
        "omega0": pb.omega0, "omega0_source": res.omega0_source,
        "omega0_paper": pb.model.omega0_paper, "observable": pb.observable.text,
        "horizon": pb.horizon, "window": pb.window, "window_start": pb.window_start,
        "method": pb.integrator.method if pb.model.kind == "ode" else "map",
        "rtol": pb.integrator.rtol, "atol": pb.integrator.atol, "lanes": lanes_attr(res.stats),
        "variables": ",".join(pb.model.variables),
        "parameters": ",".join(f"{k}={v!r}" for k, v in zip(pb.model.parameters, pb.params)),
        "n_total": res.phase.size, "n_failed": res.n_failed, "summary": res.summary,
    }
    attrs["adaptive"] = int(pb.adaptive)
    dims = tuple(res.coords)
    groups, gattrs, gcoords = {}, {}, {}
    if res.cycle is not None:
        groups["cycle"], gattrs["cycle"], gcoords["cycle"] = _cycle_group(res.cycle,
                                                                          pb.model.variables)
    if res.check is not None:
        groups["convergence_check"], gattrs["convergence_check"] = _check_group(res.check)
    coords = dict(res.coords)
    data = {"phase": (dims, res.phase), "status": (dims, res.status), "nfev": (dims, res.nfev),
            "horizon_used": (dims, res.horizon), "converged": (dims, res.converged)}
    if res.initial is not None:  # explicit points: their states, one row per point
        coords["variable"] = np.arange(pb.model.dim)
        data["initial"] = (("point", "variable"), res.initial)
    if res.gradient is not None:
        coords["variable"] = np.arange(pb.model.dim)
        data["gradient"] = ((*dims, "variable"), res.gradient)
        data["gradient_status"] = (dims, res.gradient_status)
        norm = res.gradient_norm
        ok = np.isfinite(norm)
        attrs.update({"gradient_failed": int(np.count_nonzero(~ok)),
                      "gradient_norm_min": float(norm[ok].min()) if ok.any() else np.nan,
                      "gradient_norm_max": float(norm[ok].max()) if ok.any() else np.nan,
                      "seconds_gradient": res.gradient_seconds})
    return {"attrs": attrs, "coords": coords, "data": data, "groups": groups,
            "group_attrs": gattrs, "group_coords": gcoords}


def write_cycle(path: Path, cycle: CycleResult, *, model, omega0_paper: float, config_text: str,
                config_json: str, profile: str | None, reference) -> Path:
    attrs = base_attrs("cycle", config_text, config_json, profile, model.name)
    members, cattrs, gcoords = _cycle_group(cycle, model.variables)
    attrs.update(cattrs)
    attrs["omega0_paper"] = omega0_paper
    if reference is not None:
        attrs["omega0_reference"] = reference.omega0
        attrs["omega0_reference_source"] = reference.source
    coords = {"cycle_phase": cycle.phases, "variable": np.arange(model.dim)}
    data = {"points": (("cycle_phase", "variable"), cycle.points),
            "cycle_time": (("cycle_phase",), np.asarray(cycle.phases) / cycle.omega0)}
    if cycle.floquet is not None:
        fl = cycle.floquet
        coords["floquet"] = np.arange(len(fl.multipliers))
        data["floquet_multipliers"] = (("floquet",), fl.multipliers)
        data["floquet_exponents"] = (("floquet",), fl.exponents)
        if fl.monodromy is not None:
            coords["column"] = np.arange(model.dim)
            data["monodromy"] = (("variable", "column"), fl.monodromy)
        attrs["floquet_trivial_error"] = fl.trivial_error
        attrs["floquet_stable"] = int(fl.stable)
    group = {k: members[k] for k in ("ranges", "point")}
    return write_result(path, attrs=attrs, coords=coords, data=data, groups={"cycle": group},
                        group_coords={"cycle": {k: gcoords[k] for k in ("variable", "bound")}})


def write_psc(path: Path, res, *, config_text: str, config_json: str,
              profile: str | None) -> Path:
    """The psc result contract (extends the phase one): datasets epsilon, mean_f, frac_above
    (one row per δθ), phase_center, valid, f, infinitesimal_coefficient on epsilon_mid (1 −
    the local slope d ln⟨f⟩/d ln ε between successive ε); attributes alpha, alpha_stderr,
    beta, fit_range, alpha_mdelta (per δθ), n_valid, n_total, and where an automatic fit
    range leaves out smaller resolved ε, beta_small_epsilon, alpha_small_epsilon_stderr and
    fit_range_small_epsilon (the fit over the smallest-ε flat region)."""
    pb = res.problem
    s = res.sensitivity
    attrs = base_attrs("psc", config_text, config_json, profile, pb.model.name)
    attrs.update({
        "omega0": pb.omega0, "omega0_source": res.omega0_source, "horizon": pb.horizon,
        "window": pb.window, "method": pb.integrator.method if pb.model.kind == "ode" else "map",
        "rtol": pb.integrator.rtol, "atol": pb.integrator.atol, "lanes": lanes_attr(res.stats),
        "observable": pb.observable.text, "observable_complex": int(pb.observable.is_complex),
        "direction": res.direction, "epsilon_resolvable": s.resolvable,
        "alpha": s.fit.slope, "alpha_stderr": s.fit.stderr,
        "alpha_regression_stderr": s.fit.regression_stderr, "beta": s.beta,
        "fit_range": np.array(s.fit.eps_range), "fit_decades": s.fit.decades,
        "fit_warnings": "; ".join(s.fit.warnings), "noise_floor": s.noise_floor,
        "delta_theta": s.delta_theta,
        "alpha_mdelta": np.array([f.slope for f in s.fits_mdelta]),
        "alpha_mdelta_stderr": np.array([f.stderr for f in s.fits_mdelta]),
        "n_valid": s.n_valid, "n_total": s.n_total, "summary": res.stats.summary,
    })
    if res.reference_beta is not None:
        attrs["beta_paper"] = res.reference_beta
    small = getattr(s, "small_epsilon", None)
    if small is not None:
        attrs.update({"beta_small_epsilon": 1.0 - small.slope,
                      "alpha_small_epsilon_stderr": small.stderr,
                      "fit_range_small_epsilon": np.array(small.eps_range)})
    valid = np.isfinite(res.phase_center)
    coords = {res.variable: res.samples, "epsilon": s.epsilon, "delta_theta": s.delta_theta,
              "epsilon_mid": s.eps_mid}
    f_full = np.full((len(res.samples), len(s.epsilon)), np.nan)
    f_full[valid] = s.f
    data = {
        "mean_f": (("epsilon",), s.mean_f),
        "frac_above": (("delta_theta", "epsilon"), s.frac_above),
        "phase_center": ((res.variable,), res.phase_center),
        "valid": ((res.variable,), valid.astype(np.int8)),
        "f": ((res.variable, "epsilon"), f_full),
        "phase_minus": ((res.variable, "epsilon"), res.phase_minus),
        "phase_plus": ((res.variable, "epsilon"), res.phase_plus),
        "infinitesimal_coefficient": (("epsilon_mid",), s.infinitesimal),
        "resolved": (("epsilon",), (s.epsilon >= s.resolvable).astype(np.int8)),
    }
    attrs.update(tail_attrs(s))
    data.update(tail_data(s))
    if s.mean_f_stderr is not None:  # a stratified sample
        data["mean_f_stderr"] = (("epsilon",), s.mean_f_stderr)
        data["n_effective"] = (("epsilon",), s.n_effective)
    if res.segment is not None:
        attrs["segment"] = json.dumps(res.segment.model_dump(mode="json"), sort_keys=True)
        attrs["segment_placed"] = int(res.placement is not None)
    groups, gattrs = {}, {}
    if res.check is not None:
        groups["convergence_check"], gattrs["convergence_check"] = _check_group(res.check)
    return write_result(path, attrs=attrs, coords=coords, data=data, groups=groups,
                        group_attrs=gattrs)


def tail_attrs(s) -> dict:
    """Heavy-tail diagnostics of a SensitivityResult as attributes."""
    t = s.tails
    if t is None:
        return {}
    return {"alpha_subsets": t.alpha_subsets, "alpha_subset_stderr": t.alpha_subset_stderr,
            "tail_warnings": "; ".join(t.warnings)}


def tail_data(s) -> dict:
    t = s.tails
    if t is None:
        return {}
    return {"top1pct_share": (("epsilon",), t.top1pct_share),
            "top10_share": (("epsilon",), t.top10_share),
            "n_effective": (("epsilon",), t.n_effective),
            "n_above": (("delta_theta", "epsilon"), t.n_above),
            "n_needed": (("epsilon",), t.n_needed)}


def read_psc_curve(path: Path) -> dict:
    """What an overlay figure needs from a psc result file."""
    import h5py

    with h5py.File(path, "r") as f:
        a = f.attrs
        desc = ""
        try:
            import json

            desc = json.loads(a["config_resolved"]).get("description", "")
        except (KeyError, ValueError):
            pass
        return {"label": desc or str(a["model"]), "model": str(a["model"]),
                "epsilon": f["epsilon"][()], "mean_f": f["mean_f"][()],
                "alpha": float(a["alpha"]), "alpha_stderr": float(a["alpha_stderr"]),
                "beta": float(a["beta"]), "fit_range": tuple(a["fit_range"]),
                "beta_paper": float(a["beta_paper"]) if "beta_paper" in a else None}


def read_psc_phases(path: Path) -> dict:
    """The phases a psc result stores, for a study to reuse: ``resolved`` (the resolved config
    as stored), ``segment`` (the set A as run), ``omega0`` and ``omega0_source``, ``coord``
    (n,) on the segment's variable, ``epsilon`` (m,), ``center`` (n,), ``minus`` and ``plus``
    (n, m), ``code_fingerprint`` (None in files written before it was recorded).  OSError or
    KeyError when the file is not a readable psc result."""
    import json

    import h5py

    with h5py.File(path, "r") as f:
        a = f.attrs
        if a.get("command") != "psc":
            raise KeyError(f"written by `{a.get('command')}`, not `psc`")
        segment = json.loads(a["segment"])
        return {"resolved": json.loads(a["config_resolved"]), "segment": segment,
                "omega0": float(a["omega0"]), "omega0_source": str(a["omega0_source"]),
                "coord": f[segment["variable"]][()],
                "epsilon": f["epsilon"][()], "center": f["phase_center"][()],
                "minus": f["phase_minus"][()], "plus": f["phase_plus"][()],
                "code_fingerprint": a.get("code_fingerprint")}


def write_ftle(path: Path, res, *, config_text: str, config_json: str,
               profile: str | None) -> Path:
    """Dataset ``ftle`` on the grid coordinates (as in phase); attributes horizon, threshold."""
    attrs = base_attrs("ftle", config_text, config_json, profile, res.model.name)
    attrs.update({"horizon": res.horizon,
                  "method": res.integrator.method if res.model.kind == "ode" else "map",
                  "rtol": res.integrator.rtol, "atol": res.integrator.atol,
                  "variables": ",".join(res.model.variables),
                  "n_total": res.ftle.size, "n_failed": int(np.count_nonzero(res.status)),
                  "summary": res.stats.summary})
    attrs["lanes"] = lanes_attr(res.stats)
    if res.threshold is not None:
        attrs["threshold"] = res.threshold
    dims = tuple(res.coords)
    groups, gattrs, gcoords = {}, {}, {}
    if res.cycle is not None:
        groups["cycle"], gattrs["cycle"], gcoords["cycle"] = _cycle_group(res.cycle,
                                                                          res.model.variables)
    return write_result(path, attrs=attrs, coords=res.coords,
                        data={"ftle": (dims, res.ftle), "status": (dims, res.status),
                              "nfev": (dims, res.nfev)}, groups=groups, group_attrs=gattrs,
                        group_coords=gcoords, fixed=res.fixed)


def write_trajectories(path: Path, res, *, config_text: str, config_json: str,
                       profile: str | None) -> Path:
    pb = res.problem
    attrs = base_attrs("trajectories", config_text, config_json, profile, pb.model.name)
    attrs.update({"omega0": pb.omega0, "omega0_source": res.omega0_source,
                  "horizon": pb.horizon, "labels": json.dumps(list(res.labels)),
                  "variables": ",".join(pb.model.variables)})
    coords = {"trajectory": np.arange(len(res.labels)), "time": res.time,
              "variable": np.arange(pb.model.dim)}
    return write_result(path, attrs=attrs, coords=coords, data={
        "states": (("trajectory", "time", "variable"), res.states),
        "initial": (("trajectory", "variable"), res.initial),
        "phase": (("trajectory",), res.phase)})


def read_phase_grid(path: Path) -> dict:
    """Coordinates and Θ of a 2-D phase result, for overlays."""
    import h5py

    with h5py.File(path, "r") as f:
        phase = f["phase"][()]
        names = [d.label for d in f["phase"].dims]
        return {"coords": [f[n][()] for n in names], "phase": phase, "names": names}


def read_phase(path: Path, model):
    """A phase result file back as a :class:`~fractaliso_cli.results.PhaseResult` of
    ``model`` (for redrawing: the problem holds the model and the recorded settings, the run
    statistics only its summary)."""
    import types

    import h5py

    from ..results import PhaseResult

    with h5py.File(path, "r") as f:
        a = dict(f.attrs)
        names = [d.label for d in f["phase"].dims]
        coords = {n: f[n][()] for n in names}
        arrays = {k: f[k][()] for k in ("phase", "status", "nfev", "horizon_used", "converged")}
        cycle = types.SimpleNamespace(points=f["cycle/points"][()]) if "cycle" in f else None
        initial = f["initial"][()] if "initial" in f else None
        gradient = f["gradient"][()] if "gradient" in f else None
        gradient_status = f["gradient_status"][()] if "gradient_status" in f else None
        fixed = read_fixed(f)
    problem = types.SimpleNamespace(model=model, adaptive=bool(int(a.get("adaptive", 0))),
                                    settle_tol=float(a.get("settle_tol", 0.0) or 0.0),
                                    omega0=float(a["omega0"]))
    stats = types.SimpleNamespace(summary=str(a.get("summary", "")))
    return PhaseResult(problem, str(a.get("omega0_source", "")), coords, fixed,
                       arrays["phase"], arrays["status"], arrays["nfev"], arrays["horizon_used"],
                       arrays["converged"], cycle, stats, None, initial=initial,
                       gradient=gradient, gradient_status=gradient_status,
                       gradient_seconds=float(a.get("seconds_gradient", np.nan)))
