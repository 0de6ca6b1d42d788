"""What ``fractaliso models --config`` prints: a model as the tool understands it.

Display for the command line; it sits here only because it reads a user model's details.
"""

from __future__ import annotations

import math

import numpy as np

from ..base import Model
from .build import UserModel


def describe_model(model: Model, params=None) -> str:
    """The model's name, variables, parameters, equations (and for a user model the derived
    Jacobian, start point and generated file), observable, ω0 and phase settings."""
    params = model.parameter_vector() if params is None else np.asarray(params)
    user = ", user-defined" if isinstance(model, UserModel) else ""
    lines = [f"{model.name}  ({model.kind}{user}) {model.title}"]
    mod = (f"   (mod: {', '.join(f'{k} mod {v:g}' for k, v in model.moduli.items())})"
           if model.moduli else "")
    lines.append(f"  variables: {', '.join(model.variables)}{mod}")
    lines.append("  parameters: " + (", ".join(f"{k}={float(v)!r}" for k, v in
                                              zip(model.parameters, params)) or "none"))
    if isinstance(model, UserModel):
        lines.append(model.details)
    else:
        lines.append(f"  {model.summary}")
    omega = (f"{model.omega0_paper:.12g}" if math.isfinite(model.omega0_paper)
             else "not given (use phase.omega0 = \"computed\")")
    lines.append(f"  model defaults: g = {model.observable}, omega0 = {omega}, horizon T = "
                 f"{model.horizon:g}, window = {model.window}, rtol = {model.rtol:g}, "
                 f"atol = {model.atol:g}")
    if isinstance(model, UserModel):
        if model.start is not None:
            lines.append(f"  start: ({', '.join(repr(v) for v in model.start)})")
        lines.append(f"  compiled from: {model.source_path}")
    return "\n".join(lines)
