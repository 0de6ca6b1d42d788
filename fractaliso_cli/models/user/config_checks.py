"""Checks of a user-defined model against the rest of its config (called by ``config``).

This belongs to the configuration layer: it reads a validated config (duck-typed, nothing is
imported from it) and reports problems as :class:`UserModelError` naming the field.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .build import UserModel, structure_of
from .errors import UserModelError
from .evaluate import evaluate_rhs


def _fmt_point(model, x) -> str:
    return ", ".join(f"{v}={float(c):.6g}" for v, c in zip(model.variables, x))


def _require_finite(model: UserModel, field_name: str, where: str, x) -> None:
    f, aux = evaluate_rhs(model, x)
    bad = [i for i in range(model.dim) if not np.isfinite(f[i])]
    if not bad:
        return
    i = bad[0]
    bad_aux = [a for a, v in aux.items() if not np.isfinite(v)]
    lhs = f"{model.variables[i]}'" if model.kind == "map" else f"d{model.variables[i]}/dt"
    msg = (f"the right-hand side is not finite at {where} ({_fmt_point(model, x)}): "
           f"{lhs} = {structure_of(model).equations[i].text!r} gives {f[i]}")
    if bad_aux:
        msg += f" (auxiliary {bad_aux[0]!r} is {aux[bad_aux[0]]})"
    values = ", ".join(f"{k}={v:g}" for k, v in model.parameters.items()) or "none"
    raise UserModelError(field_name, f"{msg}; check the equations, the parameters ({values}) "
                                     "and the point")


def check_user_config(cfg, model: UserModel) -> None:
    """The checks of a user model that need the rest of the config (after the generic ones):
    ω0 available if "paper" is asked for, a start point, and a finite right-hand side at the
    start points and on the grid (at its corners, edge midpoints and centre: an error only if
    it is non-finite at all of them, since part of a grid may lie outside the domain)."""
    if cfg.phase.omega0 == "paper" and not math.isfinite(model.omega0_paper):
        raise UserModelError("phase.omega0", f"model {model.name!r} is user-defined without "
                             "model.omega0, so there is no model frequency to use (\"paper\" is "
                             "the default): set phase.omega0 = \"computed\" (found by `cycle` "
                             "from model.start), or a number, or give model.omega0")
    if model.start is None and cfg.cycle.start is None:
        target = "invariant circle" if model.kind == "map" else "cycle"
        raise UserModelError("model.start", f"a user-defined model needs a start point near "
                             f"its attracting {target} (where `cycle` starts): give "
                             f"model.start = [...] with "
                             f"{model.dim} values ({', '.join(model.variables)}), or cycle.start")
    if model.start is not None:
        _require_finite(model, "model.start", "the start point model.start", model.start)
    if cfg.cycle.start is not None:
        _require_finite(model, "cycle.start", "the start point cycle.start", cfg.cycle.start)
    grid = getattr(cfg, "grid", None)
    if grid is not None and grid.axes:
        axes = {v: (a.start, 0.5 * (a.start + a.stop), a.stop) for v, a in grid.axes.items()}
        points = []
        for combo in itertools.product(*axes.values()):
            x = np.empty(model.dim)
            for v, c in zip(axes, combo):
                x[model.index(v)] = c
            for v, c in grid.fixed.items():
                x[model.index(v)] = c
            points.append(x)
        if all(not np.all(np.isfinite(evaluate_rhs(model, x)[0])) for x in points):
            _require_finite(model, "grid", "every sampled grid point, e.g.", points[0])
