"""Evaluating a user-defined model's right-hand side with NumPy, without compiling anything.

NumPy semantics (1/0 = inf, log(-1) = nan, warnings silenced), so a configuration check can
say which equation is not finite where, before any kernel is built.
"""

from __future__ import annotations

import numpy as np

from .visitor import ExpressionFold


class _NumPy(ExpressionFold):
    def __init__(self, env: dict):
        self.env = env

    def number(self, value):
        return np.float64(float(value))

    def constant(self, constant):
        return np.float64(constant.value)

    def name(self, name):
        return self.env[name]

    def binary(self, op, left, right, node):
        return op.numpy(left, right)

    def unary(self, op, operand):
        return op.numpy(operand)

    def compare(self, ops, operands):
        return all(bool(op.numpy(operands[i], operands[i + 1])) for i, op in enumerate(ops))

    def boolean(self, op, values):
        return op.numpy(bool(v) for v in values)

    def call(self, function, args):
        return np.float64(function.numpy(*args))

    def bool_as_number(self, value):
        return np.float64(1.0 if value else 0.0)


def evaluate_expressions(auxiliary, equations, env: dict) -> tuple[np.ndarray, dict]:
    """F and the auxiliaries from checked expressions; ``env`` maps the variables and
    parameters to their values (the auxiliaries are added to it, in order)."""
    fold = _NumPy(env)
    aux = {}
    with np.errstate(all="ignore"):
        for a, e in auxiliary:
            env[a] = aux[a] = fold(e.tree)
        f = np.array([fold(e.tree) for e in equations], dtype=np.float64)
    return f, aux


def evaluate_rhs(model, x, params=None) -> tuple[np.ndarray, dict[str, float]]:
    """F(x) and the auxiliaries of a user model built in this process, from its checked
    trees (``params``: the parameter vector, default the model's)."""
    from .build import structure_of

    structure = structure_of(model)
    params = model.parameter_vector() if params is None else params
    env = {v: np.float64(x[i]) for i, v in enumerate(model.variables)}
    env.update({p: np.float64(params[i]) for i, p in enumerate(model.parameters)})
    return evaluate_expressions(structure.auxiliary, structure.equations, env)
