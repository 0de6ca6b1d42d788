"""Result files read back as the objects their figures are drawn from (`fractaliso plot`).

Each reader returns the command's result (or a stand-in with the attributes its figure
reads): the stored arrays as they are, nothing recomputed but the small fits a figure draws.
Run statistics are kept as their summary only; the model comes from the caller.
"""

from __future__ import annotations

import json
import types
from pathlib import Path

import h5py
import numpy as np

from .hdf5 import read_fixed


def _attrs(f: h5py.File) -> dict:
    return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


def _stats(a: dict):
    return types.SimpleNamespace(summary=str(a.get("summary", "")))


def _cycle_points(f: h5py.File):
    return types.SimpleNamespace(points=f["cycle/points"][()]) if "cycle/points" in f else None


def read_cycle(path: Path, model):
    """(model, the cycle) as the cycle command returns them."""
    from ..analysis.cycle import CycleResult
    from ..analysis.floquet import Floquet

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        floquet = None
        if "floquet_multipliers" in f:
            floquet = Floquet(f["floquet_multipliers"][()], f["floquet_exponents"][()],
                              float(a["floquet_trivial_error"]),
                              f["monodromy"][()] if "monodromy" in f else None)
        cycle = CycleResult(float(a["period"]), float(a["omega0"]), f["cycle/point"][()],
                            f["cycle/ranges"][()], f["cycle_phase"][()], f["points"][()],
                            float(a["phase_of_point"]), int(a["returns"]),
                            float(a["return_error"]), floquet)
    return model, cycle


def read_ftle(path: Path, model):
    from ..results import FtleResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        names = [d.label for d in f["ftle"].dims]
        coords = {n: f[n][()] for n in names}
        arrays = [f[k][()] for k in ("ftle", "status", "nfev")]
        fixed, cycle = read_fixed(f), _cycle_points(f)
    threshold = float(a["threshold"]) if "threshold" in a else None
    return FtleResult(model, float(a["horizon"]), threshold, coords, fixed, *arrays, None,
                      _stats(a), cycle=cycle, lanes=_lanes(a.get("lanes", "auto")))


def _lanes(value) -> int | str:
    text = str(value)
    return int(text) if text.isdigit() else text


def trajectory_labels(text: str) -> list[str]:
    """The ``labels`` attribute of a trajectories file: a JSON list (older files: joined by
    commas)."""
    return json.loads(text) if text.startswith("[") else text.split(",")


def read_trajectories(path: Path, model, variable: str):
    from ..results import TrajectoriesResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        arrays = [f[k][()] for k in ("initial", "time", "states", "phase")]
    problem = types.SimpleNamespace(model=model, omega0=float(a["omega0"]))
    return TrajectoriesResult(problem, str(a.get("omega0_source", "")),
                              trajectory_labels(str(a["labels"])), *arrays, variable)


def read_sweep(path: Path):
    from ..results.sweep import SweepResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        p = str(a["parameter"])
        scales = {k for k, v in f.items() if isinstance(v, h5py.Dataset) and v.is_scale}
        data = {k: v[()] for k, v in f.items() if isinstance(v, h5py.Dataset)
                and k not in scales and k != "status"}
        coords = {k: f[k][()] for k in scales if k != p}
        if "phase" in data:  # the grid's axes in the order of the phase fields
            dims = f["phase"].dims
            coords = {dims[i].label: coords[dims[i].label] for i in range(1, len(dims))}
        values, status = f[p][()], f["status"][()]
    return SweepResult(str(a["of"]), p, str(a["model"]), values, data, status, coords,
                       tuple(filter(None, str(a.get("variables", "")).split(","))),
                       json.loads(a.get("how", "[]")), float(a.get("wall_s", 0.0)))


def read_placement(path: Path, model):
    """A place result: the coarse phase field, its high-variation set and the proposals."""
    from ..analysis.placement import SegmentProposal

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        names = [d.label for d in f["phase"].dims]
        coords = {n: f[n][()] for n in names}
        theta, mask = f["phase"][()], f["high_variation"][()].astype(bool)
    proposals = [SegmentProposal(**p) for p in json.loads(a["proposals"])]
    problem = types.SimpleNamespace(model=model, omega0=float(a["omega0"]))
    return types.SimpleNamespace(problem=problem, coords=coords, theta=theta, mask=mask,
                                 proposals=proposals, stats=_stats(a))


def read_study(path: Path, model):
    """A study: per level its label, setting, β with its errors and ⟨f⟩(ε)."""
    from ..analysis.study import Verdict
    from ..results.study import StudyLevel, StudyResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        d = {k: f[k][()] for k in ("setting", "beta", "beta_stderr", "beta_subset_stderr",
                                   "mean_f", "epsilon", "wall_s", "nfev")}
    levels = []
    for k, (label, how) in enumerate(zip(json.loads(a["labels"]), json.loads(a["how"]))):
        sens = types.SimpleNamespace(
            epsilon=d["epsilon"], mean_f=d["mean_f"][k], beta=float(d["beta"][k]),
            fit=types.SimpleNamespace(stderr=float(d["beta_stderr"][k])),
            tails=types.SimpleNamespace(alpha_subset_stderr=float(d["beta_subset_stderr"][k])))
        levels.append(StudyLevel(label, float(d["setting"][k]), sens, float(d["wall_s"][k]),
                                 int(d["nfev"][k]), how))
    problem = types.SimpleNamespace(model=model, omega0=float(a["omega0"]))
    return StudyResult(str(a["kind"]), problem, str(a.get("omega0_source", "")), levels,
                       Verdict(str(a["verdict"]), str(a["verdict_text"])),
                       json.loads(a.get("spread", "{}") or "{}"),
                       float(a["beta_paper"]) if "beta_paper" in a else None,
                       float(a.get("wall_s", 0.0)),
                       horizon=json.loads(a.get("horizon_summary", "{}") or "{}"))


def read_iprc(path: Path, model):
    """An infinitesimal prc result: both curves and the accuracy figures as stored."""
    from ..analysis.iprc import AdjointPrc, FiniteApproach, GradientPrc, IprcResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        d = {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}
        cycle = types.SimpleNamespace(points=f["cycle/points"][()], omega0=float(a["cycle_omega0"]),
                                      period=float(a["period"]))
    problem = types.SimpleNamespace(model=model, omega0=float(a["omega0"]),
                                    observable=types.SimpleNamespace(text=str(a["observable"])))
    adjoint = AdjointPrc(d["iprc_adjoint"], float(a["adjoint_correction"]),
                         float(a["adjoint_closure"]), float(a["adjoint_trivial_error"]),
                         d["monodromy"])
    gradient = GradientPrc(d["iprc_gradient"], np.full(len(d["theta"]), np.nan + 0j),
                           d["status"])
    finite = None
    if "finite_scaled" in d:
        finite = FiniteApproach(d["amplitude"], np.asarray(a["direction"], dtype=float),
                                str(a["direction_label"]), d["finite_scaled"],
                                d["finite_errors"], float(a["finite_order"]))
    return IprcResult(problem, str(a.get("omega0_source", "")), cycle, d["theta"], d["states"],
                      adjoint, gradient,
                      list(filter(None, str(a.get("warnings", "")).split("; "))),
                      {"adjoint": float(a.get("seconds_adjoint", np.nan)),
                       "gradient": float(a.get("seconds_gradient", np.nan))},
                      float(a.get("gradient_transient", np.nan)), finite)


def read_prc(path: Path, model):
    """A prc result: both curves as stored, their box counts counted again from the stored
    Z (a count of boxes, nothing integrated); an infinitesimal one by :func:`read_iprc`."""
    from ..analysis.prc import graph_box_dimension
    from ..results.prc import PrcCurve, PrcResult

    with h5py.File(path, "r") as f:
        kind = f.attrs.get("prc_kind", "finite")
    if (kind.decode() if isinstance(kind, bytes) else str(kind)) == "infinitesimal":
        return read_iprc(path, model)
    with h5py.File(path, "r") as f:
        a = _attrs(f)
        d = {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}
        cycle = types.SimpleNamespace(points=f["cycle/points"][()])

    def box(theta, z, window):
        try:
            return graph_box_dimension(theta, z, x_range=window)
        except ValueError:
            return None

    def curve(suffix, window):
        theta, z = d["theta" + suffix], d["z" + suffix]
        states = d.get("states" + suffix)
        if states is None:  # files without the close-up's states: from the full cycle's
            full = d["theta"]
            states = np.column_stack([np.interp(theta, full, d["states"][:, i],
                                                period=2 * np.pi)
                                      for i in range(d["states"].shape[1])])
        reference = d.get("reference_phase" + suffix, theta)
        return PrcCurve(theta, states, d["phase" + suffix], z, d["status" + suffix],
                        reference, window, [box(theta, z[k], window) for k in range(len(z))])

    full = curve("", (0.0, 2 * np.pi))
    closeup = curve("_closeup", tuple(float(v) for v in a["closeup_window"])) \
        if "theta_closeup" in d else None
    problem = types.SimpleNamespace(model=model, omega0=float(a["omega0"]),
                                    adaptive=bool(int(a.get("adaptive", 0))))
    beta = float(a["beta"]) if np.isfinite(float(a.get("beta", np.nan))) else None
    return PrcResult(problem, str(a.get("omega0_source", "")), cycle,
                     np.asarray(a["direction"], float), str(a["direction_label"]),
                     np.atleast_1d(a["amplitudes"]), str(a.get("reference", "theta")), full,
                     closeup, d["check_theta"], d["check_phase"], float(a["check_error"]),
                     beta, str(a.get("beta_source", "")),
                     list(filter(None, str(a.get("warnings", "")).split("; "))), _stats(a))


def read_network(path: Path, models: list, observables: list, name: str,
                 description: str):
    """A network result; ``models`` and ``observables`` (g, an Observable) per member, and the
    run's ``name`` and ``description``, from its config."""
    from ..results.network import MemberResult, NetworkResult

    with h5py.File(path, "r") as f:
        a = _attrs(f)
        per = {k: f[k][()] for k in ("theta", "xi", "phase", "phase_perturbed", "status",
                                     "nfev", "error")}
        pulses, thresholds = f["pulse_fraction"][()], f["threshold"][()]
    labels, sources = json.loads(a["labels"]), json.loads(a["beta_source"])
    names, directions = str(a["models"]).split(","), str(a["directions"]).split(",")
    omega_sources, methods = str(a["omega0_source"]).split(","), str(a["method"]).split(",")
    members = []
    for i, (model, g) in enumerate(zip(models, observables)):
        integ = types.SimpleNamespace(rtol=float(a["rtol"][i]), method=methods[i])
        problem = types.SimpleNamespace(model=model, observable=g, omega0=float(a["omega0"][i]),
                                        horizon=float(a["horizon"][i]), integrator=integ)
        beta = float(a["beta"][i])
        members.append(MemberResult(
            labels[i], names[i], model.title, beta if np.isfinite(beta) else None, sources[i],
            directions[i], float(a["v_range"][i]),
            types.SimpleNamespace(period=float(a["period"][i])), omega_sources[i], problem,
            *(per[k][i] for k in ("theta", "xi", "phase", "phase_perturbed", "status", "nfev",
                                  "error"))))
    return NetworkResult(name, description, int(a["seed"]), int(a["neurons"]),
                         float(a["noise"]), pulses, thresholds, int(a["repetitions"]),
                         str(a["phases_mode"]), str(a["sort"]), members, _stats(a))
