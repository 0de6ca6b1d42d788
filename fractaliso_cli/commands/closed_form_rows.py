"""Report rows of the phase reduction against closed forms (Section R of the report): a job
with ``closed_form = "stuart_landau"`` is judged by :mod:`fractaliso_cli.closed_forms` at the
parameters its result file was computed with.  These bands hold at every size, so ``--quick``
keeps them (``Row.closed_form``)."""

from __future__ import annotations

import json
import math

import numpy as np

from .. import closed_forms as cf
from ..results.rows import Row, settings_of

# What each method reaches on the shipped config (measured on its full and quick sizes, both
# within a tenth of these): ω0 and the exponents to about 1e-12 relative, Z by both methods to
# 5e-13, ψ to 6e-8 relative (its bias ε^(2/3) r^(-1/3) of the extrapolation, which the run
# estimates as psi_error: at most 5.8e-7 there).
OMEGA0_RTOL = 1e-10
EXPONENT_RTOL = 1e-9
IPRC_ATOL = 1e-8
PSI_RTOL = 2e-7
PSI_FIT_ABOVE = 0.1  # c is fitted where |1 − μ/r²| exceeds this (away from the cycle)


def _parameters(attrs) -> tuple[float, float, float]:
    return cf.stuart_landau_parameters(json.loads(attrs["config_resolved"])["model"]
                                       ["parameters"])


def _row(job, section, key, quantity, value, band, evidence, attrs, reference=None, note=""):
    return Row(f"{job.id}:{key}", section, f"Stuart-Landau: {quantity}", value,
               reference=reference, band=band, evidence=f"closed form {evidence}",
               settings=settings_of(attrs), note=note, closed_form=True)


def _around(target: float, rtol: float) -> tuple[float, float]:
    return (target - rtol * abs(target), target + rtol * abs(target))


def cycle(job, result, attrs, section) -> list[Row]:
    """ω0 against ω − bμ, the non-trivial Floquet exponent against −2μ."""
    from ..io.hdf5 import read_datasets

    mu, w, b = _parameters(attrs)
    omega0 = cf.stuart_landau_omega0(mu, w, b)
    exponents = read_datasets(result, "floquet_exponents")["floquet_exponents"]
    nontrivial = float(np.real(exponents[np.argmax(np.abs(exponents))]))
    lam = cf.stuart_landau_floquet_exponent(mu)
    return [
        _row(job, section, "omega0", "ω0", float(attrs["omega0"]),
             _around(omega0, OMEGA0_RTOL), f"ω − bμ × (1 ± {OMEGA0_RTOL:g})", attrs, omega0),
        _row(job, section, "floquet", "the non-trivial Floquet exponent", nontrivial,
             _around(lam, EXPONENT_RTOL), f"−2μ × (1 ± {EXPONENT_RTOL:g})", attrs, lam,
             note=f"trivial multiplier within {float(attrs['floquet_trivial_error']):.1e} "
                  "of 1"),
    ]


def prc(job, result, attrs, section) -> list[Row]:
    """max over θ of |Z − ∇Θ| for the adjoint and for the gradient of the Fourier average."""
    from ..io.hdf5 import read_datasets

    _, _, b = _parameters(attrs)
    d = read_datasets(result, "states", "iprc_adjoint", "iprc_gradient")
    exact = cf.stuart_landau_iprc(d["states"], b)
    out = []
    for key, label in (("iprc_adjoint", "adjoint"), ("iprc_gradient", "gradient")):
        error = np.abs(d[key] - exact)
        value = float(np.max(error)) if np.isfinite(error).all() else math.nan
        out.append(_row(job, section, label, f"max |Z − ∇Θ| over θ, the {label} method",
                        value, (0.0, IPRC_ATOL),
                        f"Z = (−y − bx, x − by)/r², within {IPRC_ATOL:g}", attrs,
                        note=f"{len(exact)} phases"))
    return out


def isostable(job, result, attrs, section) -> list[Row]:
    """The eigenvalue against −2μ; ψ against c (1 − μ/r²), c fitted (the normalisation)."""
    from ..io.hdf5 import dims_of, read_datasets

    mu, _, b = _parameters(attrs)
    axes = dims_of(result, "psi")
    d = read_datasets(result, *axes, "psi", "psi_error")
    if tuple(axes) != ("x", "y"):
        raise ValueError(f"the Stuart-Landau rows need psi on an (x, y) grid, not {axes}")
    shape = cf.stuart_landau_isostable_shape(d["x"], d["y"], mu)
    psi = d["psi"]
    ok = np.isfinite(psi) & np.isfinite(shape)
    fit = ok & (np.abs(shape) > PSI_FIT_ABOVE)
    c = float(np.median(psi[fit] / shape[fit]))
    error = np.abs(psi[ok] - c * shape[ok])
    relative = float(np.max(error / np.abs(c * shape[ok])))
    within = float(np.mean(error <= d["psi_error"][ok]))
    lam = cf.stuart_landau_floquet_exponent(mu)
    return [
        _row(job, section, "eigenvalue", "the isostable eigenvalue", float(attrs["eigenvalue"]),
             _around(lam, EXPONENT_RTOL), f"−2μ × (1 ± {EXPONENT_RTOL:g})", attrs, lam),
        _row(job, section, "psi", "max relative |ψ − c (1 − μ/r²)| on the grid", relative,
             (0.0, PSI_RTOL), f"ψ ∝ 1 − μ/r², within {PSI_RTOL:g} relative", attrs,
             note=f"{int(ok.sum())} points; c = {c:.9g} (√(1 + b²)/2 = "
                  f"{math.sqrt(1 + b * b) / 2:.9g} at μ = 1); the run's error estimate "
                  f"bounds the actual error at {within:.0%} of the points"),
    ]
