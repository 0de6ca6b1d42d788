"""The model declaration shared by every command.

A model is data plus compiled functions: the names of its variables and parameters, the
paper's defaults, and numba-compiled ``rhs``/``jac`` functions that the integrator kernels
call.  Compiled functions are referenced by module and attribute name so that the kernel
generator (:mod:`fractaliso_cli.integrate.codegen`) can import them as globals of a generated
module, which keeps numba's on-disk cache valid across processes.

Signatures of the compiled functions (all arrays float64, written in place):

``rhs(x, p, dx)``
    ODE: dx = F(x; p).  Map: dx = F(x; p), the map *before* any modulo reduction.
``jac(x, p, J)``
    J[i, j] = dF_i / dx_j, shape (n, n).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Literal

import numpy as np


@dataclass(frozen=True)
class ReferenceCycle:
    """Accurate cycle values computed independently (provenance in ``source``)."""

    omega0: float
    period: float
    point: tuple[float, ...]
    source: str


@dataclass(frozen=True)
class Model:
    """One dynamical system: an ODE x' = F(x) or a map x(t+1) = F(x(t)).

    Attributes
    ----------
    name : registry key, ASCII (used in configs and on the command line).
    kind : ``"ode"`` or ``"map"``.
    variables : ordered state variable names.
    parameters : ordered parameter names and the paper's default values.
    module, rhs_name, jac_name : where the compiled ``rhs`` and ``jac`` live.
    observable : default observable g: the name of a state variable (the paper's table of
        simulation parameters) or, for a user-defined model, an expression or a pair
        (:mod:`.observable`).
    omega0_paper : the frequency printed in the paper (Table table_simu).
    horizon, rtol, atol, window : the paper's settings for the phase (Appendix C).
    moduli : for maps, variable name -> period of the modulo reduction.
    reference : accurate cycle values, or None.
    domain_radius : a trajectory with any |x_i| above this has escaped (NaN phase).
    title : human-readable name; summary : equations and paper section.
    cache_key : folded into the kernel module's hash (user-defined models: their content hash).
    error_dim : how many leading state components the step control weighs (0: all; the
        variational system of :mod:`fractaliso_cli.analysis.variational`: its x).
    """

    name: str
    kind: Literal["ode", "map"]
    variables: tuple[str, ...]
    parameters: dict[str, float]
    module: str
    rhs_name: str
    jac_name: str
    observable: str | tuple[str, str]
    omega0_paper: float
    horizon: float
    rtol: float = 1e-6
    atol: float = 1e-300
    window: Literal["full", "last_period"] = "full"
    moduli: dict[str, float] = field(default_factory=dict)
    reference: ReferenceCycle | None = None
    domain_radius: float = 1e8
    title: str = ""
    summary: str = ""
    cache_key: str = ""
    error_dim: int = 0

    @property
    def dim(self) -> int:
        return len(self.variables)

    def index(self, variable: str) -> int:
        """Position of ``variable`` in the state vector (ValueError if unknown)."""
        try:
            return self.variables.index(variable)
        except ValueError:
            raise ValueError(
                f"model '{self.name}' has no variable '{variable}'; "
                f"its variables are {', '.join(self.variables)}"
            ) from None

    def parameter_vector(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        """Parameters in declaration order, defaults replaced by ``overrides``."""
        overrides = overrides or {}
        unknown = sorted(set(overrides) - set(self.parameters))
        if unknown:
            raise ValueError(
                f"model '{self.name}' has no parameter {', '.join(map(repr, unknown))}; "
                f"its parameters are {', '.join(self.parameters)}"
            )
        values = {**self.parameters, **overrides}
        return np.array([float(values[k]) for k in self.parameters], dtype=np.float64)

    def modulus_vector(self) -> np.ndarray:
        """Per-variable period of the modulo reduction (0 = none), shape (dim,)."""
        return np.array([float(self.moduli.get(v, 0.0)) for v in self.variables])

    def compiled(self):
        """The compiled (rhs, jac) pair."""
        mod = importlib.import_module(self.module)
        return getattr(mod, self.rhs_name), getattr(mod, self.jac_name)
