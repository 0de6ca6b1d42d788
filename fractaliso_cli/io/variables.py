"""What the variables of a result file mean: ``long_name`` and ``units`` (CF conventions), and
the integration status codes as ``flag_values``/``flag_meanings``.

State coordinates are in the model's own units (the paper's: mV and ms for the neurons,
dimensionless otherwise), recorded as units "1" where the model gives none.
"""

from __future__ import annotations

_KNOWN = {
    "phase": ("asymptotic phase Θ", "rad"),
    "phase_center": ("asymptotic phase Θ at the sample points", "rad"),
    "phase_minus": ("Θ at x − ε e", "rad"),
    "phase_plus": ("Θ at x + ε e", "rad"),
    "status": ("integration status", "1"),
    "nfev": ("right-hand-side evaluations", "1"),
    "horizon_used": ("horizon T used", "model time units"),
    "converged": ("phase settled (1), not by T_max (0), fixed horizon (-1)", "1"),
    "ftle": ("largest finite-time Lyapunov exponent", "1/model time unit"),
    "epsilon": ("perturbation size ε", "model units"),
    "f_mean": ("mean phase difference ⟨f⟩(ε)", "rad"),
    "resolved": ("ε resolved by double precision at the sample points (1) or not (0)", "1"),
    "cycle_phase": ("phase on the cycle", "rad"),
    "theta": ("phase θ on the cycle", "rad"),
    "z": ("finite phase response Z_e(θ)", "rad"),
    "error": ("phase error Δθ", "rad"),
    "time": ("time", "model time units"),
    "cycle_time": ("time along the cycle from its phase-0 point", "model time units"),
    "variable": ("index of the state variable (in the order of the variables attribute)", "1"),
    "bound": ("0: minimum, 1: maximum", "1"),
    "phases": ("phase θ on the cycle", "rad"),
    "points": ("states on the cycle", "model units"),
    "point": ("a state on the cycle", "model units"),
    "ranges": ("range of each variable on the cycle", "model units"),
    "floquet": ("index of the Floquet multiplier (0: the trivial one, then by decreasing "
                "modulus)", "1"),
    "floquet_multipliers": ("Floquet multipliers: eigenvalues of the monodromy matrix (a "
                            "map's invariant circle: e^λ per iteration, λ its Lyapunov "
                            "exponents)", "1"),
    "floquet_exponents": ("Floquet exponents log(multiplier) / T0 (a map's: per iteration)",
                          "1 / model time units"),
    "monodromy": ("monodromy matrix M(T0) from the cycle point", "1"),
    "mean_f_stderr": ("standard error of the stratified estimate of ⟨f⟩(ε)", "rad"),
    "gradient": ("phase gradient ∂Θ/∂x_k along each state variable: Im(∂A/∂x_k / A) from the "
                 "Fourier averages of the variational system over the phase's fixed window "
                 "(NaN where it failed)", "rad / model units"),
    "gradient_status": ("integration status of the phase gradient (the variational system's "
                        "integration)", "1"),
    "iprc_adjoint": ("infinitesimal PRC Z(θ) = ∇Θ on the cycle, by the adjoint equation",
                     "rad / model units"),
    "iprc_gradient": ("infinitesimal PRC Z(θ) = ∇Θ on the cycle, by the gradient of the "
                      "Fourier average", "rad / model units"),
    "column": ("column of the monodromy matrix: the initial perturbation's variable", "1"),
    "finite_scaled": ("finite PRC over the amplitude, Z_e(θ) / |e| = (Θ(x^γ(θ) + e) − "
                      "Θ(x^γ(θ))) / |e|", "rad / model units"),
    "finite_errors": ("max over θ of |Z_e(θ) / |e| − Z(θ) · ê|, Z by the adjoint equation",
                      "rad / model units"),
    "psi": ("slowest isostable coordinate ψ: the Richardson step over ψ_t = e^{−λt} w(θ_t) · "
            "(φ(t, x) − γ(θ_t)) at psi_time and one sample step later (ψ(x_c + s v) ≈ s for "
            "the unit slow Floquet vector v at the first cycle point)", "model units"),
    "psi_early": ("ψ_t at psi_time, before the Richardson step", "model units"),
    "psi_error": ("estimated error of ψ: the remaining bias (ψ_t − ψ)² / |ψ| plus the "
                  "amplified integration error", "model units"),
    "psi_time": ("time t at which the point was close enough to the cycle", "model time units"),
    "psi_status": ("integration status of ψ (the phase's where the phase failed)", "1"),
    "cycle_states": ("state on the cycle at phase θ", "model units"),
    "isostable_response": ("∇ψ on the cycle: the left Floquet vector w(θ) of the slowest "
                           "multiplier (the isostable response curve)", "1"),
    "slow_vector": ("unit right Floquet vector v of the slowest multiplier at the first cycle "
                    "point", "1"),
}


def describe(name: str, attrs: dict) -> dict:
    """CF attributes of the variable ``name`` of a result file with root ``attrs``."""
    if name in _KNOWN:
        long_name, units = _KNOWN[name]
        out = {"long_name": long_name, "units": units}
    else:
        variables = str(attrs.get("variables", "")).split(",")
        what = "state variable" if name in variables else name.replace("_", " ")
        out = {"long_name": f"{what} {name}" if name in variables else what, "units": "1"}
    if name in ("status", "gradient_status", "psi_status"):
        from ..integrate.api import STATUS_NAMES

        out["flag_values"] = list(STATUS_NAMES)
        out["flag_meanings"] = " ".join(STATUS_NAMES.values())
    return out
