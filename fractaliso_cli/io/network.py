"""The result files of `fractaliso network`: HDF5 (the contract of :mod:`.hdf5`), plus
the Markdown and CSV tables."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .hdf5 import write_result
from .results import _check_group, base_attrs, nan_if_none


def write_network(path: Path, res, *, config_text: str, config_json: str,
                  profile: str | None) -> Path:
    """Datasets over (member, repetition, pulse_fraction, neuron): ``theta``, ``xi``,
    ``phase``, ``phase_perturbed``, ``error``; ``status``/``nfev`` with a last ``copy`` axis
    (0: x + e, 1: x + e(1 + ξ/‖e‖)); summaries ``mean_error``, ``max_error``
    (member, repetition, pulse_fraction), ``overall_mean``/``overall_max``
    (member, repetition), ``frac_above`` (..., threshold); the paper's tables as
    ``paper_mean``/``paper_max`` (member, pulse_fraction; NaN where it has none).  Per-member
    values (labels, models, beta, v_range, omega0, period) are root attributes."""
    from ..paper import NETWORK_MAX, NETWORK_MEAN, paper_row

    ms = res.members
    attrs = base_attrs("network", config_text, config_json, profile,
                       ",".join(m.model for m in ms))
    attrs.update({
        "labels": json.dumps([m.label for m in ms]), "models": ",".join(m.model for m in ms),
        "beta": np.array([nan_if_none(m.beta) for m in ms]),
        "beta_source": json.dumps([m.beta_source for m in ms]),
        "directions": ",".join(m.direction for m in ms),
        "v_range": np.array([m.v_range for m in ms]),
        "omega0": np.array([m.problem.omega0 for m in ms]),
        "omega0_source": ",".join(m.omega0_source for m in ms),
        "period": np.array([m.cycle.period for m in ms]),
        "horizon": np.array([m.problem.horizon for m in ms]),
        "rtol": np.array([m.problem.integrator.rtol for m in ms]),
        "method": ",".join(m.problem.integrator.method for m in ms),
        "neurons": res.neurons, "noise": res.noise, "seed": res.seed,
        "repetitions": res.repetitions, "phases_mode": res.phases_mode, "sort": res.sort,
        "n_failed": np.array([m.n_failed for m in ms]), "summary": res.stats.summary,
    })
    coords = {"member": np.arange(len(ms)), "repetition": np.arange(res.repetitions),
              "pulse_fraction": res.pulse_fractions, "neuron": np.arange(res.neurons),
              "copy": np.arange(2), "threshold": res.thresholds}
    d4 = ("member", "repetition", "pulse_fraction", "neuron")

    def stack(name):
        return np.stack([getattr(m, name) for m in ms])

    def paper(table, f):
        return np.array([nan_if_none(paper_row(table, m.model, f)) for m in ms])

    data = {
        "theta": (d4, stack("theta")), "xi": (d4, stack("xi")), "phase": (d4, stack("phase")),
        "phase_perturbed": (d4, stack("phase_perturbed")), "error": (d4, stack("error")),
        "status": (d4 + ("copy",), stack("status")), "nfev": (d4 + ("copy",), stack("nfev")),
        "mean_error": (d4[:3], res.mean_error()), "max_error": (d4[:3], res.max_error()),
        "overall_mean": (d4[:2], res.overall_mean()), "overall_max": (d4[:2], res.overall_max()),
        "frac_above": (d4[:3] + ("threshold",), res.frac_above()),
        "overall_frac_above": (d4[:2] + ("threshold",), res.overall_frac_above()),
        "paper_mean": (("member", "pulse_fraction"),
                       np.stack([paper(NETWORK_MEAN, f) for f in res.pulse_fractions], axis=1)),
        "paper_max": (("member", "pulse_fraction"),
                      np.stack([paper(NETWORK_MAX, f) for f in res.pulse_fractions], axis=1)),
        "paper_overall_mean": (("member",), paper(NETWORK_MEAN, None)),
        "paper_overall_max": (("member",), paper(NETWORK_MAX, None)),
    }
    if all(m.horizon_used is not None for m in ms):
        data["horizon_used"] = (d4 + ("copy",), stack("horizon_used"))
        data["converged"] = (d4 + ("copy",), stack("converged"))
    groups, gattrs = {}, {}
    for i, m in enumerate(ms):
        if m.check is not None:
            groups[f"convergence_check_{i}"], gattrs[f"convergence_check_{i}"] = \
                _check_group(m.check)
            gattrs[f"convergence_check_{i}"]["label"] = m.label
    return write_result(path, attrs=attrs, coords=coords, data=data, groups=groups,
                        group_attrs=gattrs)


def write_text(path: Path, text: str) -> Path:
    """Write a text file atomically (temporary file and rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path
