"""User-defined models: an ODE or a map written in a config's ``[model]`` table.

A ``[model]`` table with ``kind`` defines a model instead of naming a built-in one::

    [model]
    name = "my_vdp"                      # any name except a built-in model's
    kind = "ode"                         # or "map"
    variables = ["x", "y"]               # the state vector, in this order
    parameters = { mu = 1.0 }            # name -> value (the order is the parameter vector's)
    auxiliary = { s = "1 - x**2" }       # optional: name -> expression, evaluated in order;
                                         # each may use the variables, the parameters and
                                         # the auxiliaries defined before it
    equations = { x = "y", y = "mu*s*y - x" }   # variable -> right-hand side (Python syntax)
    observable = "y"                     # g (default: the first variable)
    omega0 = 0.942958                    # optional; without it use phase.omega0 = "computed"
    start = [2.0, 0.0]                   # a point near the attracting cycle (required unless
                                         # cycle.start is given): where `cycle` starts
    # optional, with their defaults: horizon = 100.0 (ODE; a map: 5000 iterations),
    # rtol = 1e-6, atol = 1e-300 (pure relative control), window = "full",
    # domain_radius = 1e8, title = "<name> (user-defined ode|map)",
    # moduli = { y = 1.0 } (maps only: the variables reduced modulo their period)

Expressions are Python syntax restricted to numbers, the names above, ``+ - * / **``, unary
minus, comparisons (``< <= > >= == !=``, chained, combined with ``and``/``or``/``not``; a
comparison used as a number is 1 or 0), the constants ``pi`` and ``e`` and the functions of
:data:`~.vocabulary.FUNCTIONS`.

How an expression becomes compiled code, one module per step:

- :mod:`.vocabulary`: the language, each operation spelled once for every backend;
- :mod:`.checking`: parse and check into a checked tree (errors name the field);
- :mod:`.visitor`: the one walk over a checked tree, shared by the three backends below;
- :mod:`.lowering`: numba source of the right-hand side, operation for operation as written;
- :mod:`.symbolic`: the sympy Jacobian, printed as numba source;
- :mod:`.evaluate`: the right-hand side evaluated with NumPy, without compiling;
- :mod:`.source` and :mod:`.build`: the generated module's text, then the model, loaded through
  :mod:`fractaliso_cli.models.generated`.

Two modules serve the layers above: :mod:`.config_checks` (checks against the rest of a config)
and :mod:`.describe` (what ``fractaliso models --config`` prints).

User models are not put in the global registry: they live in their config.  A user model's
name may not be a built-in model's (so results and messages cannot confuse the two).
"""

from .build import (
    _BY_MODULE,
    _MODELS,
    _STRUCTURES,
    DEFAULT_ATOL,
    DEFAULT_HORIZON,
    DEFAULT_RADIUS,
    DEFAULT_RTOL,
    USER_FIELDS,
    UserModel,
    _restore,
    load_module,
    user_model,
)
from .checking import MAX_DEPTH, MAX_EXPRESSION_LENGTH, CheckedExpression, parse_expression
from .config_checks import check_user_config
from .describe import describe_model
from .errors import UserModelError
from .evaluate import evaluate_rhs
from .symbolic import to_sympy as _to_sympy
from .vocabulary import CONSTANTS, FUNCTIONS

__all__ = [
    "CONSTANTS", "DEFAULT_ATOL", "DEFAULT_HORIZON", "DEFAULT_RADIUS", "DEFAULT_RTOL",
    "FUNCTIONS", "MAX_DEPTH", "MAX_EXPRESSION_LENGTH", "USER_FIELDS", "CheckedExpression",
    "UserModel", "UserModelError", "_BY_MODULE", "_MODELS", "_STRUCTURES", "_restore",
    "_to_sympy", "check_user_config", "describe_model", "evaluate_rhs", "load_module",
    "parse_expression", "user_model",
]
