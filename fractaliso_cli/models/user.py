"""User-defined models: an ODE or a map written in a config's ``[model]`` table (issue 4).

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
comparison used as a number is 1 or 0), the constants ``pi`` and ``e`` and the functions
:data:`FUNCTIONS` (``where(c, a, b)`` is a if c else b; ``minimum``/``maximum`` of two values).

How an expression becomes compiled code (no user text is ever passed to ``eval``/``exec``):

1. ``ast.parse(text, mode="eval")``, then a walk that admits only the node types above and
   rejects everything else (attribute access, subscripts, calls of anything but the allowed
   functions by name, lambdas, comprehensions, strings, ...) with a :class:`UserModelError`
   naming the field (``model.equations.V``), the expression and the offending token;
2. the right-hand side is printed from that checked tree as numba source, operation for
   operation in the order written (so a model typed as in a built-in's source gives the same
   floating-point numbers), auxiliaries as local variables;
3. the tree is converted to sympy and differentiated: auxiliaries by the chain rule
   (dA_k/dx_j = ∂A_k/∂x_j + Σ_m ∂A_k/∂A_m dA_m/dx_j), ``where``/``minimum``/``maximum`` as
   piecewise functions (the derivative of where(c, a, b) is where(c, a', b')), abs' = sign;
   the Jacobian is printed as numba source by :func:`_sym_code`;
4. the generated module (``rhs``/``jac`` compiled with ``njit(cache=True)``, error model
   "numpy" so that 1/0 gives inf and an escaped trajectory rather than an exception) is
   written to :func:`~fractaliso_cli.integrate.codegen.cache_dir` as
   ``fractaliso_user_model_<hash>.py``, the hash being that of its own text, i.e. of the
   model's content (variables, parameter names, auxiliaries, equations; not the parameter
   values, which are passed at run time).  It is written once and imported under that name;
   numba's on-disk cache beside it, and the kernel module that imports it, are therefore
   reused by every later run of a model with the same content.

User models are not put in the global registry: they live in their config.  A user model's
name may not be a built-in model's (so results and messages cannot confuse the two).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import itertools
import json
import keyword
import math
import os
import re
import sys
import threading
from dataclasses import dataclass, field, fields
from types import ModuleType

import numpy as np

from .base import Model

# name -> number of arguments
FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "tanh": 1, "sinh": 1, "cosh": 1, "exp": 1, "log": 1,
    "log1p": 1, "expm1": 1, "sqrt": 1, "abs": 1, "arcsin": 1, "arccos": 1, "arctan": 1,
    "arctan2": 2, "minimum": 2, "maximum": 2, "where": 3,
}
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}

_CODE_FUNCTIONS = {
    "sin": "_math.sin", "cos": "_math.cos", "tan": "_math.tan", "tanh": "_math.tanh",
    "sinh": "_math.sinh", "cosh": "_math.cosh", "exp": "_math.exp", "log": "_math.log",
    "log1p": "_math.log1p", "expm1": "_math.expm1", "sqrt": "_math.sqrt", "abs": "_math.fabs",
    "arcsin": "_math.asin", "arccos": "_math.acos", "arctan": "_math.atan",
    "arctan2": "_math.atan2", "minimum": "_minimum", "maximum": "_maximum",
}
_NUMPY_FUNCTIONS = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "tanh": np.tanh, "sinh": np.sinh,
    "cosh": np.cosh, "exp": np.exp, "log": np.log, "log1p": np.log1p, "expm1": np.expm1,
    "sqrt": np.sqrt, "abs": np.abs, "arcsin": np.arcsin, "arccos": np.arccos,
    "arctan": np.arctan, "arctan2": np.arctan2, "minimum": np.minimum, "maximum": np.maximum,
}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_BAD_BINOPS = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitAnd: "&",
               ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
            ast.NotEq: "!="}
_FORBIDDEN = {
    ast.Attribute: "attribute access", ast.Subscript: "subscripts", ast.Slice: "slices",
    ast.Lambda: "lambda functions", ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions", ast.DictComp: "comprehensions",
    ast.GeneratorExp: "generator expressions", ast.List: "lists", ast.Tuple: "tuples",
    ast.Set: "sets", ast.Dict: "dicts", ast.Starred: "starred arguments",
    ast.NamedExpr: "assignment expressions (:=)", ast.JoinedStr: "f-strings",
    ast.FormattedValue: "f-strings", ast.Await: "await", ast.Yield: "yield",
    ast.YieldFrom: "yield",
}
_HINT = ("an expression may use numbers, the model's names, + - * / **, comparisons, "
         "and/or/not, pi, e and the functions " + ", ".join(FUNCTIONS))
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_EXPRESSION_LENGTH = 20_000
MAX_DEPTH = 200
_INT_EXPONENT_MAX = 2 ** 31

USER_FIELDS = ("title", "variables", "equations", "auxiliary", "moduli", "observable",
               "omega0", "horizon", "rtol", "atol", "window", "start", "domain_radius")
"""The [model] fields that only a user-defined model (one with ``kind``) has."""

DEFAULT_HORIZON = {"ode": 100.0, "map": 5000}
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-300
DEFAULT_RADIUS = 1e8


class UserModelError(ValueError):
    """A problem in a user-defined model; ``field`` is the dotted config path."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


# --------------------------------------------------------------------------------------------
# Parsing and checking


@dataclass
class _Expr:
    """One checked expression: nodes of ``tree`` carry ``_fi_type`` ("num" or "bool")."""

    field: str
    text: str
    tree: ast.expr


def _int_literal(node) -> int | None:
    """The value of an integer literal (or its negation), else None."""
    sign = 1
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -1 if isinstance(node.op, ast.USub) else 1
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return sign * node.value
    return None


class _Checker:
    def __init__(self, field: str, text: str, scope: dict[str, str], later: set[str]):
        self.field, self.text, self.scope, self.later = field, text, scope, later

    def fail(self, node, problem: str, hint: str = ""):
        token = ast.get_source_segment(self.text, node) if hasattr(node, "col_offset") else None
        token = token or type(node).__name__
        msg = f"{problem}: {token!r} in the expression {self.text!r}"
        raise UserModelError(self.field, msg + (f"; {hint}" if hint else ""))

    def _scope_text(self) -> str:
        groups = {}
        for name, kind in self.scope.items():
            groups.setdefault(kind, []).append(name)
        plural = {"variable": "variables", "parameter": "parameters",
                  "auxiliary": "auxiliaries"}
        parts = [f"{plural[kind]} {', '.join(names)}" for kind, names in groups.items()]
        return "names in scope: " + "; ".join([*parts, "constants pi, e"])

    def visit(self, node, depth: int = 0) -> str:
        if depth > MAX_DEPTH:
            self.fail(node, f"expression nested more than {MAX_DEPTH} deep",
                      "split it with auxiliary definitions")
        kind = self._visit(node, depth)
        node._fi_type = kind
        return kind

    def number(self, node, depth):
        self.visit(node, depth + 1)  # a comparison used as a number counts 1 or 0

    def condition(self, node, depth):
        if self.visit(node, depth + 1) != "bool":
            self.fail(node, "a condition must be a comparison",
                      "write e.g. where(V > 0, a, b) or (x > 0) and (y < 1)")

    def _visit(self, node, depth) -> str:
        if isinstance(node, ast.Constant):
            value = node.value
            if type(value) not in (int, float):
                self.fail(node, "only numbers are allowed as constants", _HINT)
            try:
                if not math.isfinite(float(value)):
                    raise OverflowError
            except OverflowError:
                self.fail(node, "number too large")
            return "num"
        if isinstance(node, ast.Name):
            if node.id in self.scope or node.id in CONSTANTS:
                return "num"
            if node.id in FUNCTIONS:
                self.fail(node, "function used without arguments",
                          f"call it, e.g. {node.id}(...)")
            if node.id in self.later:
                self.fail(node, "auxiliary used before its definition",
                          "an auxiliary may use only those defined before it (they are "
                          "evaluated in order)")
            self.fail(node, "unknown name", self._scope_text())
        if isinstance(node, ast.BinOp):
            if type(node.op) not in _BINOPS:
                sym = _BAD_BINOPS.get(type(node.op), type(node.op).__name__)
                hint = "use ** for powers" if sym == "^" else "allowed: + - * / **"
                self.fail(node, f"operator {sym!r} is not allowed", hint)
            self.number(node.left, depth)
            self.number(node.right, depth)
            return "num"
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, (ast.USub, ast.UAdd)):
                self.number(node.operand, depth)
                return "num"
            if isinstance(node.op, ast.Not):
                self.condition(node.operand, depth)
                return "bool"
            self.fail(node, "operator '~' is not allowed", "allowed: + - * / **")
        if isinstance(node, ast.Compare):
            for op in node.ops:
                if type(op) not in _COMPARE:
                    self.fail(node, f"comparison {type(op).__name__!r} is not allowed",
                              "allowed: < <= > >= == !=")
            for operand in (node.left, *node.comparators):
                self.number(operand, depth)
            return "bool"
        if isinstance(node, ast.BoolOp):
            for operand in node.values:
                self.condition(operand, depth)
            return "bool"
        if isinstance(node, ast.Call):
            func = node.func
            if not isinstance(func, ast.Name):
                self.fail(func, "only the allowed functions can be called, by name", _HINT)
            if func.id not in FUNCTIONS:
                if func.id in self.scope:
                    self.fail(func, f"{self.scope[func.id]} {func.id!r} is not a function")
                self.fail(func, "function not allowed",
                          "allowed functions: " + ", ".join(FUNCTIONS))
            if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
                self.fail(node, "keyword or starred arguments are not allowed")
            if len(node.args) != FUNCTIONS[func.id]:
                self.fail(node, f"{func.id}() takes {FUNCTIONS[func.id]} argument"
                          f"{'s' if FUNCTIONS[func.id] > 1 else ''}, got {len(node.args)}")
            args = list(node.args)
            if func.id == "where":
                self.condition(args.pop(0), depth)
            for a in args:
                self.number(a, depth)
            return "num"
        if isinstance(node, ast.IfExp):
            self.fail(node, "conditional expressions are not allowed",
                      "use where(condition, a, b)")
        what = _FORBIDDEN.get(type(node), f"{type(node).__name__} nodes")
        self.fail(node, f"{what} not allowed", _HINT)
        raise AssertionError  # pragma: no cover


def parse_expression(field: str, text, scope: dict[str, str],
                     later: set[str] | frozenset = frozenset()) -> _Expr:
    """Parse and check ``text``; ``scope`` maps the names it may use to their kind."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        text = repr(float(text))
    if not isinstance(text, str):
        raise UserModelError(field, f"an expression is a string, not {text!r}")
    text = text.strip()
    if not text:
        raise UserModelError(field, "empty expression")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise UserModelError(field, f"expression longer than {MAX_EXPRESSION_LENGTH} "
                                    "characters")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        lines = text.splitlines() or [""]
        line = lines[min(max((exc.lineno or 1) - 1, 0), len(lines) - 1)]
        col = max((exc.offset or 1) - 1, 0)
        near = line[col:col + 12] or "end of the expression"
        raise UserModelError(field, f"syntax error in the expression {text!r} at column "
                                    f"{col + 1} (near {near!r}): {exc.msg}") from None
    except (RecursionError, MemoryError, ValueError) as exc:
        raise UserModelError(field, f"cannot parse the expression {text[:80]!r}: "
                                    f"{type(exc).__name__}") from None
    _Checker(field, text, scope, set(later)).visit(tree.body)
    return _Expr(field, text, tree.body)


def _check_name(field: str, name, taken: dict[str, str], what: str) -> str:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise UserModelError(field, f"{what} name {name!r} is not valid: use letters, digits "
                                    "and _, starting with a letter")
    if keyword.iskeyword(name):
        raise UserModelError(field, f"{what} name {name!r} is a Python keyword")
    if name in FUNCTIONS:
        raise UserModelError(field, f"{what} {name!r} shadows the function {name}()")
    if name in CONSTANTS:
        raise UserModelError(field, f"{what} {name!r} shadows the constant {name}")
    if name in taken:
        raise UserModelError(field, f"{what} {name!r} is already the name of a {taken[name]}")
    return name


# --------------------------------------------------------------------------------------------
# Code generation: the right-hand side from the checked tree, in the order written


def _code(node) -> str:
    """numba source of a checked expression: the same tree (so the same operations in the same
    order), with constants, function names and ``where`` spelled for numba; printed by
    ``ast.unparse`` (minimal parentheses) and checked to parse back to that tree."""
    tree = ast.fix_missing_locations(ast.Expression(_code_tree(node)))
    text = ast.unparse(tree)
    if ast.dump(ast.parse(text, mode="eval")) != ast.dump(tree):  # pragma: no cover
        raise AssertionError(f"generated code does not round-trip: {text}")
    return text


def _code_tree(node, want: str = "num") -> ast.expr:
    t = _code_tree_raw(node)
    if want == "num" and node._fi_type == "bool":
        return ast.IfExp(test=t, body=ast.Constant(1.0), orelse=ast.Constant(0.0))
    return t


def _code_tree_raw(node) -> ast.expr:
    if isinstance(node, ast.Constant):
        return ast.Constant(float(node.value))
    if isinstance(node, ast.Name):
        if node.id in CONSTANTS:
            return ast.Constant(CONSTANTS[node.id])
        return ast.Name(node.id, ast.Load())
    if isinstance(node, ast.BinOp):
        right = _code_tree(node.right)
        n = _int_literal(node.right)
        if isinstance(node.op, ast.Pow) and n is not None and abs(n) <= _INT_EXPONENT_MAX:
            # an integer power: numba multiplies (x ** 2 is x * x, as written by hand)
            right = ast.Constant(n) if n >= 0 else ast.UnaryOp(ast.USub(), ast.Constant(-n))
        return ast.BinOp(_code_tree(node.left), type(node.op)(), right)
    if isinstance(node, ast.UnaryOp):
        want = "bool" if isinstance(node.op, ast.Not) else "num"
        return ast.UnaryOp(type(node.op)(), _code_tree(node.operand, want))
    if isinstance(node, ast.Compare):
        return ast.Compare(_code_tree(node.left), [type(op)() for op in node.ops],
                           [_code_tree(c) for c in node.comparators])
    if isinstance(node, ast.BoolOp):
        return ast.BoolOp(type(node.op)(), [_code_tree(v, "bool") for v in node.values])
    if isinstance(node, ast.Call):
        name = node.func.id
        if name == "where":
            c, a, b = node.args
            return ast.IfExp(test=_code_tree(c, "bool"), body=_code_tree(a),
                             orelse=_code_tree(b))
        module, _, attr = _CODE_FUNCTIONS[name].rpartition(".")
        func = (ast.Attribute(ast.Name(module, ast.Load()), attr, ast.Load()) if module
                else ast.Name(attr, ast.Load()))
        return ast.Call(func, [_code_tree(a) for a in node.args], [])
    raise AssertionError(f"unchecked node {type(node).__name__}")  # pragma: no cover


# --------------------------------------------------------------------------------------------
# Symbolic form (sympy): conversion, Jacobian, code and display printing


_SYM = {}


def _sympy():
    """sympy and the helper functions (imported on first use: it takes a second)."""
    if _SYM:
        return _SYM
    import sympy as sp
    from sympy.codegen.cfunctions import expm1, log1p

    class sign_(sp.Function):  # derivative of abs; its own derivative is 0 (piecewise)
        nargs = 1

        @classmethod
        def eval(cls, arg):
            if arg.is_Number:
                return sp.sign(arg)

        def fdiff(self, argindex=1):
            return sp.Integer(0)

    class abs_(sp.Function):
        nargs = 1

        @classmethod
        def eval(cls, arg):
            if arg.is_Number:
                return sp.Abs(arg)

        def fdiff(self, argindex=1):
            return sign_(self.args[0])

    sign_.__name__ = "sign"
    abs_.__name__ = "abs"

    def minimum(a, b):
        return sp.Piecewise((a, sp.Le(a, b)), (b, True))

    def maximum(a, b):
        return sp.Piecewise((a, sp.Ge(a, b)), (b, True))

    _SYM.update(
        sp=sp, abs=abs_, sign=sign_,
        funcs={"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "tanh": sp.tanh, "sinh": sp.sinh,
               "cosh": sp.cosh, "exp": sp.exp, "log": sp.log, "log1p": log1p,
               "expm1": expm1, "sqrt": sp.sqrt, "abs": abs_, "arcsin": sp.asin,
               "arccos": sp.acos, "arctan": sp.atan, "arctan2": sp.atan2,
               "minimum": minimum, "maximum": maximum,
               "where": lambda c, a, b: sp.Piecewise((a, c), (b, True))},
        code={sp.sin: "_math.sin", sp.cos: "_math.cos", sp.tan: "_math.tan",
              sp.tanh: "_math.tanh", sp.sinh: "_math.sinh", sp.cosh: "_math.cosh",
              sp.exp: "_math.exp", sp.log: "_math.log", log1p: "_math.log1p",
              expm1: "_math.expm1", abs_: "_math.fabs", sign_: "_sign",
              sp.asin: "_math.asin", sp.acos: "_math.acos", sp.atan: "_math.atan",
              sp.atan2: "_math.atan2"},
    )
    return _SYM


def _to_sympy(node, syms: dict, want: str = "num"):
    S = _sympy()
    sp = S["sp"]
    value = _to_sympy_raw(node, syms, S)
    if want == "num" and node._fi_type == "bool":
        return sp.Piecewise((sp.Integer(1), value), (sp.Integer(0), True))
    return value


def _to_sympy_raw(node, syms, S):
    sp = S["sp"]
    if isinstance(node, ast.Constant):
        v = node.value
        if type(v) is int and abs(v) <= 2 ** 53:
            return sp.Integer(v)
        return sp.Float(float(v))
    if isinstance(node, ast.Name):
        if node.id == "pi":
            return sp.pi
        if node.id == "e":
            return sp.E
        return syms[node.id]
    if isinstance(node, ast.BinOp):
        a, b = _to_sympy(node.left, syms), _to_sympy(node.right, syms)
        op = type(node.op)
        if op is ast.Add:
            return a + b
        if op is ast.Sub:
            return a - b
        if op is ast.Mult:
            return a * b
        if op is ast.Div:
            return a / b
        if a.is_Number and b.is_Number and not (
                a.is_Integer and b.is_Integer and abs(int(b)) <= 64 and abs(int(a)) <= 2 ** 53):
            # numeric power: in floating point (an exact 9**9**9 would not finish)
            try:
                v = float(a) ** float(b)
            except (OverflowError, ZeroDivisionError):
                v = math.inf
            return sp.Float(v) if isinstance(v, float) and math.isfinite(v) else sp.nan
        return a ** b
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, ast.USub):
            return -_to_sympy(node.operand, syms)
        if isinstance(node.op, ast.UAdd):
            return _to_sympy(node.operand, syms)
        return sp.Not(_to_sympy(node.operand, syms, "bool"))
    if isinstance(node, ast.Compare):
        rel = {ast.Lt: sp.Lt, ast.LtE: sp.Le, ast.Gt: sp.Gt, ast.GtE: sp.Ge, ast.Eq: sp.Eq,
               ast.NotEq: sp.Ne}
        operands = [_to_sympy(o, syms) for o in (node.left, *node.comparators)]
        terms = [rel[type(op)](operands[i], operands[i + 1]) for i, op in enumerate(node.ops)]
        return sp.And(*terms) if len(terms) > 1 else terms[0]
    if isinstance(node, ast.BoolOp):
        values = [_to_sympy(v, syms, "bool") for v in node.values]
        return sp.And(*values) if isinstance(node.op, ast.And) else sp.Or(*values)
    if isinstance(node, ast.Call):
        name = node.func.id
        args = [_to_sympy(a, syms, "bool" if (name == "where" and i == 0) else "num")
                for i, a in enumerate(node.args)]
        return S["funcs"][name](*args)
    raise AssertionError(f"unchecked node {type(node).__name__}")  # pragma: no cover


def _num_literal(value: float) -> str:
    if math.isnan(value):
        return "_NAN"
    if math.isinf(value):
        return "_INF" if value > 0 else "(-_INF)"
    return repr(value)


def _sym_code(ex, names: dict) -> str:
    """numba source for a sympy expression (``names``: Symbol -> local variable name)."""
    S = _sympy()
    sp = S["sp"]
    if ex.is_Symbol:
        return names[ex]
    if ex is sp.true or ex is sp.false:
        return "True" if ex is sp.true else "False"
    if ex.is_Number or ex.is_NumberSymbol:
        if ex is sp.nan or ex is sp.zoo:
            return "_NAN"
        try:
            return _num_literal(float(ex))
        except (OverflowError, TypeError):
            return "_INF" if ex.is_positive else "_NAN"
    if ex.is_Add:
        return "(" + " + ".join(_sym_code(a, names) for a in ex.args) + ")"
    if ex.is_Mul:
        return "(" + " * ".join(_sym_code(a, names) for a in ex.args) + ")"
    if ex.is_Pow:
        base, expo = ex.args
        b = _sym_code(base, names)
        if expo.is_Integer and abs(int(expo)) <= _INT_EXPONENT_MAX:
            return f"({b} ** {int(expo)})"
        if expo == sp.Rational(1, 2):
            return f"_math.sqrt({b})"
        if expo == sp.Rational(-1, 2):
            return f"(1.0 / _math.sqrt({b}))"
        return f"({b} ** {_sym_code(expo, names)})"
    if isinstance(ex, sp.Piecewise):
        out = "_NAN"
        for value, cond in reversed(ex.args):
            v = _sym_code(value, names)
            out = v if cond is sp.true else f"({v} if {_sym_code(cond, names)} else {out})"
        return out
    if isinstance(ex, sp.core.relational.Relational):
        return f"({_sym_code(ex.lhs, names)} {ex.rel_op} {_sym_code(ex.rhs, names)})"
    if isinstance(ex, (sp.And, sp.Or)):
        word = " and " if isinstance(ex, sp.And) else " or "
        return "(" + word.join(_sym_code(a, names) for a in ex.args) + ")"
    if isinstance(ex, sp.Not):
        return f"(not {_sym_code(ex.args[0], names)})"
    func = S["code"].get(ex.func)
    if func is not None:
        return f"{func}({', '.join(_sym_code(a, names) for a in ex.args)})"
    raise UserModelError("model", f"the derived Jacobian contains {ex.func.__name__}(), which "
                                  f"cannot be compiled (in {ex})")


def _display(ex) -> str:
    """Readable form of a sympy expression, in the config's vocabulary."""
    S = _sympy()
    sp = S["sp"]
    from sympy.printing.str import StrPrinter

    renames = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "arctan2"}

    class Printer(StrPrinter):
        def _print_Float(self, e):
            return repr(float(e))

        def _print_Exp1(self, e):
            return "e"

        def _print_Function(self, e):
            name = renames.get(e.func.__name__, e.func.__name__)
            return f"{name}({', '.join(self._print(a) for a in e.args)})"

        def _print_Piecewise(self, e):
            out = "nan"
            for value, cond in reversed(e.args):
                v = self._print(value)
                out = v if cond is sp.true else f"where({self._print(cond)}, {v}, {out})"
            return out

        def _print_And(self, e):
            return " and ".join(f"({self._print(a)})" for a in e.args)

        def _print_Or(self, e):
            return " or ".join(f"({self._print(a)})" for a in e.args)

        def _print_Not(self, e):
            return f"not ({self._print(e.args[0])})"

    return Printer({"order": "none"}).doprint(ex)


# --------------------------------------------------------------------------------------------
# The model object


@dataclass(frozen=True)
class UserModel(Model):
    """A model defined in a config.  ``start`` is the point `cycle` starts from; ``source`` the
    generated module's text (carried so that a pickled model can be rebuilt in another
    process, e.g. a Dask worker); ``details`` what ``fractaliso models --config`` shows."""

    start: tuple[float, ...] | None = None
    source: str = field(default="", repr=False, compare=False)
    details: str = field(default="", repr=False, compare=False)

    @property
    def source_path(self) -> str:
        from ..integrate.codegen import cache_dir

        return str(cache_dir() / f"{self.module}.py")

    def __reduce__(self):
        return (_restore, (self.module, self.source,
                           {f.name: getattr(self, f.name) for f in fields(self)}))


def _restore(module: str, source: str, kwargs: dict) -> UserModel:
    load_module(module, source)
    return UserModel(**kwargs)


_LOCK = threading.RLock()
_HELPERS = '''
import math as _math

from numba import njit as _njit

_NAN = float("nan")
_INF = float("inf")


@_njit(cache=True, nogil=True, error_model="numpy")
def _minimum(a, b):
    if a != a:
        return a
    return a if a <= b else b


@_njit(cache=True, nogil=True, error_model="numpy")
def _maximum(a, b):
    if a != a:
        return a
    return a if a >= b else b


@_njit(cache=True, nogil=True, error_model="numpy")
def _sign(a):
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    return a  # 0.0 (or nan)
'''


def load_module(mod_name: str, source: str) -> ModuleType:
    """Import the generated module ``mod_name`` (writing it to the cache folder if needed).

    The file is written only when absent (or different), so its modification time, which
    numba's cache index checks, stays put and the compiled code is reused.
    """
    from ..integrate.codegen import cache_dir

    with _LOCK:
        module = sys.modules.get(mod_name)
        if module is not None:
            return module
        path = cache_dir() / f"{mod_name}.py"
        if not path.exists() or path.read_text() != source:
            tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(source)
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[mod_name]
            raise
        return module


@dataclass
class _Structure:
    """The content of a model that its compiled code depends on, parsed and generated."""

    kind: str
    variables: tuple[str, ...]
    parameters: tuple[str, ...]
    auxiliary: list[tuple[str, _Expr]]
    equations: list[_Expr]
    module: str
    source: str
    key: str
    text: list[str]  # display lines: auxiliaries, equations, Jacobian
    summary: str  # the equations on one line


_STRUCTURES: dict[str, _Structure] = {}
_MODELS: dict[str, UserModel] = {}
_BY_MODULE: dict[str, _Structure] = {}


def _as_dict(spec) -> dict:
    if hasattr(spec, "model_dump"):
        return spec.model_dump(mode="python")
    return dict(spec)


def user_model(spec) -> UserModel:
    """The model a ``[model]`` table with ``kind`` defines (``spec``: its ModelSpec or dict).

    Raises UserModelError naming the field.  Built once per content in a process.
    """
    d = _as_dict(spec)
    key = json.dumps(d, default=repr)
    with _LOCK:
        model = _MODELS.get(key)
        if model is None:
            model = _build(d)
            _MODELS[key] = model
        return model


def _build(d: dict) -> UserModel:
    from .registry import model_names

    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise UserModelError("model.name", "give the model a name")
    if name in model_names():
        raise UserModelError("model.name", f"{name!r} is a built-in model; a user-defined "
                                           "model (one with model.kind) needs another name "
                                           "(or drop kind and the equations to use the "
                                           "built-in one)")
    kind = d.get("kind")
    if kind not in ("ode", "map"):
        raise UserModelError("model.kind", f"kind is \"ode\" or \"map\", not {kind!r}")
    variables = d.get("variables")
    if not variables:
        raise UserModelError("model.variables", "a user-defined model needs its ordered list "
                                                "of variables, e.g. variables = [\"x\", \"y\"]")
    taken: dict[str, str] = {}
    for v in variables:
        taken[_check_name("model.variables", v, taken, "variable")] = "variable"
    parameters = dict(d.get("parameters") or {})
    for p, value in parameters.items():
        _check_name(f"model.parameters.{p}", p, taken, "parameter")
        taken[p] = "parameter"
        if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise UserModelError(f"model.parameters.{p}", f"value {value!r} is not a finite "
                                                          "number")
    auxiliary = dict(d.get("auxiliary") or {})
    for a in auxiliary:
        _check_name(f"model.auxiliary.{a}", a, taken, "auxiliary")
        taken[a] = "auxiliary"
    equations = dict(d.get("equations") or {})
    for v in equations:
        if v not in variables:
            raise UserModelError(f"model.equations.{v}", f"equation for {v!r}, which is not a "
                                 f"variable; the variables are {', '.join(variables)}")
    for v in variables:
        if v not in equations:
            raise UserModelError(f"model.equations.{v}", f"variable {v!r} has no equation; "
                                 f"add {v} = \"...\" to the model's equations")
    structure = _structure(kind, tuple(variables), tuple(parameters), auxiliary,
                           {v: equations[v] for v in variables})
    moduli = dict(d.get("moduli") or {})
    if moduli and kind != "map":
        raise UserModelError("model.moduli", "only a map (kind = \"map\") has moduli")
    for v, period in moduli.items():
        if v not in variables:
            raise UserModelError(f"model.moduli.{v}", f"{v!r} is not a variable; the variables "
                                 f"are {', '.join(variables)}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise UserModelError(f"model.moduli.{v}", f"the period must be a positive number, "
                                                      f"not {period!r}")
    observable = d.get("observable") or variables[0]
    if observable not in variables:
        raise UserModelError("model.observable", f"unknown variable {observable!r}; the "
                                                 f"variables are {', '.join(variables)}")
    omega0 = d.get("omega0")
    horizon = d.get("horizon")
    if horizon is None:
        horizon = DEFAULT_HORIZON[kind]
    if kind == "map" and horizon != int(horizon):
        raise UserModelError("model.horizon", "a map's horizon is a whole number of iterations")
    start = d.get("start")
    if start is not None:
        if len(start) != len(variables):
            raise UserModelError("model.start", f"needs {len(variables)} values "
                                 f"({', '.join(variables)}), got {len(start)}")
        if not all(math.isfinite(float(s)) for s in start):
            raise UserModelError("model.start", "values must be finite numbers")
        start = tuple(float(s) for s in start)
    model = UserModel(
        name=name,
        kind=kind,
        title=d.get("title") or f"{name} (user-defined {kind})",
        summary=structure.summary,
        variables=tuple(variables),
        parameters={p: float(v) for p, v in parameters.items()},
        module=structure.module,
        rhs_name="user_rhs",
        jac_name="user_jac",
        observable=observable,
        omega0_paper=float(omega0) if omega0 is not None else math.nan,
        horizon=float(horizon) if kind == "ode" else int(horizon),
        rtol=float(d.get("rtol") or DEFAULT_RTOL),
        atol=float(d.get("atol") or DEFAULT_ATOL),
        window=d.get("window") or "full",
        moduli={v: float(p) for v, p in moduli.items()},
        reference=None,
        domain_radius=float(d.get("domain_radius") or DEFAULT_RADIUS),
        cache_key=structure.key,
        start=start,
        source=structure.source,
        details="\n".join(structure.text),
    )
    return model


def _structure(kind, variables, parameters, auxiliary: dict, equations: dict) -> _Structure:
    key = json.dumps([kind, variables, parameters, list(auxiliary.items()),
                      list(equations.items())], default=repr)
    cached = _STRUCTURES.get(key)
    if cached is not None:
        return cached
    scope = {**{v: "variable" for v in variables}, **{p: "parameter" for p in parameters}}
    aux_names = list(auxiliary)
    aux: list[tuple[str, _Expr]] = []
    for i, (a, text) in enumerate(auxiliary.items()):
        aux.append((a, parse_expression(f"model.auxiliary.{a}", text, scope,
                                        later=set(aux_names[i:]))))
        scope[a] = "auxiliary"
    eqs = [parse_expression(f"model.equations.{v}", equations[v], scope) for v in variables]
    try:
        jac_lines, text, summary = _jacobian(kind, variables, parameters, aux, eqs)
        source = _module_source(variables, parameters, aux, eqs, jac_lines)
    except RecursionError:
        raise UserModelError("model.equations", "the expressions are nested too deeply to "
                             "differentiate; split them with auxiliary definitions") from None
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    module = f"fractaliso_user_model_{digest}"
    load_module(module, source)
    structure = _Structure(kind, variables, parameters, aux, eqs, module, source, digest, text,
                           summary)
    _STRUCTURES[key] = structure
    _BY_MODULE[module] = structure
    return structure


def _jacobian(kind, variables, parameters, aux, eqs):
    """Code lines of the Jacobian (after the auxiliaries) and the display lines."""
    S = _sympy()
    sp = S["sp"]
    X = [sp.Symbol(v, real=True) for v in variables]
    syms = {v: s for v, s in zip(variables, X)}
    syms.update({p: sp.Symbol(p, real=True) for p in parameters})
    A = []
    for a, _ in aux:
        syms[a] = sp.Symbol(a, real=True)
        A.append(syms[a])
    names = {s: str(s) for s in syms.values()}
    aux_sym = [_to_sympy(e.tree, syms) for _, e in aux]
    eq_sym = [_to_sympy(e.tree, syms) for e in eqs]

    code, shown = [], []
    # dA_k/dx_j by the chain rule through the earlier auxiliaries: a symbol where not zero
    D = []
    for k, Ek in enumerate(aux_sym):
        partial_a = [sp.diff(Ek, A[m]) for m in range(k)]
        row = []
        for j, xj in enumerate(X):
            d = sp.diff(Ek, xj) + sum((partial_a[m] * D[m][j] for m in range(k)
                                       if D[m][j] != 0 and partial_a[m] != 0), sp.Integer(0))
            if d == 0:
                row.append(0)
                continue
            s = sp.Symbol(f"d({aux[k][0]})/d{variables[j]}", real=True)
            names[s] = f"_d{k}_{j}"
            code.append(f"    _d{k}_{j} = {_sym_code(d, names)}")
            shown.append(f"        {s} = {_display(d)}")
            row.append(s)
        D.append(row)
    for i, Fi in enumerate(eq_sym):
        partial_a = [sp.diff(Fi, a) for a in A]
        for j, xj in enumerate(X):
            d = sp.diff(Fi, xj) + sum((partial_a[k] * D[k][j] for k in range(len(A))
                                       if D[k][j] != 0 and partial_a[k] != 0), sp.Integer(0))
            code.append(f"    _J[{i}, {j}] = {_sym_code(d, names)}")
            if d != 0:
                shown.append(f"        J[{variables[i]}, {variables[j]}] = {_display(d)}")
    text = []
    if aux:
        text.append("  auxiliary (in order):")
        text += [f"    {a} = {_display(s)}" for (a, _), s in zip(aux, aux_sym)]
    text.append("  equations (as understood):")
    eq_text = []
    for v, s in zip(variables, eq_sym):
        lhs = f"{v}'" if kind == "map" else f"d{v}/dt"
        eq_text.append(f"{lhs} = {_display(s)}")
    text += [f"    {line}" for line in eq_text]
    text.append("  derived Jacobian J[i, j] = dF_i/dx_j (entries not shown are 0):")
    text += shown
    return code, text, ";  ".join(eq_text)


def _module_source(variables, parameters, aux, eqs, jac_lines) -> str:
    unpack = [f"    {v} = _x[{i}]" for i, v in enumerate(variables)]
    unpack += [f"    {p} = _p[{i}]" for i, p in enumerate(parameters)]
    aux_lines = [f"    {a} = {_code(e.tree)}" for a, e in aux]
    deco = '@_njit(cache=True, nogil=True, error_model="numpy")'
    rhs = [deco, "def user_rhs(_x, _p, _dx):", *unpack, *aux_lines]
    rhs += [f"    _dx[{i}] = {_code(e.tree)}  # {' '.join(e.text.split())}"
            for i, e in enumerate(eqs)]
    jac = [deco, "def user_jac(_x, _p, _J):", *unpack, *aux_lines, *jac_lines]
    header = ("# Generated by fractaliso from a user-defined model (a config's [model] table).\n"
              "# Do not edit: the file name is a hash of this text, i.e. of the model's content\n"
              f"# (variables {', '.join(variables)}; parameters {', '.join(parameters) or '-'})"
              ".\n# noqa\n")
    return "\n".join([header + _HELPERS, "", *rhs, "", "", *jac, ""])


# --------------------------------------------------------------------------------------------
# Checks against a config, description


def evaluate_rhs(model: UserModel, x, params=None) -> tuple[np.ndarray, dict[str, float]]:
    """F(x) and the auxiliaries, evaluated from the checked trees with NumPy semantics
    (1/0 = inf, log(-1) = nan) and without compiling anything."""
    structure = _BY_MODULE[model.module]
    params = model.parameter_vector() if params is None else params
    env = {v: np.float64(x[i]) for i, v in enumerate(model.variables)}
    env.update({p: np.float64(params[i]) for i, p in enumerate(model.parameters)})
    aux = {}
    with np.errstate(all="ignore"):
        for a, e in structure.auxiliary:
            env[a] = aux[a] = _evaluate(e.tree, env)
        f = np.array([_evaluate(e.tree, env) for e in structure.equations], dtype=np.float64)
    return f, aux


def _evaluate(node, env, want="num"):
    v = _evaluate_raw(node, env)
    if want == "num" and node._fi_type == "bool":
        return np.float64(1.0 if v else 0.0)
    return v


def _evaluate_raw(node, env):
    if isinstance(node, ast.Constant):
        return np.float64(float(node.value))
    if isinstance(node, ast.Name):
        return np.float64(CONSTANTS[node.id]) if node.id in CONSTANTS else env[node.id]
    if isinstance(node, ast.BinOp):
        a, b = _evaluate(node.left, env), _evaluate(node.right, env)
        op = type(node.op)
        if op is ast.Add:
            return a + b
        if op is ast.Sub:
            return a - b
        if op is ast.Mult:
            return a * b
        if op is ast.Div:
            return np.divide(a, b)
        return np.power(a, b)
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, ast.USub):
            return -_evaluate(node.operand, env)
        if isinstance(node.op, ast.UAdd):
            return _evaluate(node.operand, env)
        return not _evaluate(node.operand, env, "bool")
    if isinstance(node, ast.Compare):
        ops = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater,
               ast.GtE: np.greater_equal, ast.Eq: np.equal, ast.NotEq: np.not_equal}
        values = [_evaluate(o, env) for o in (node.left, *node.comparators)]
        return all(bool(ops[type(op)](values[i], values[i + 1]))
                   for i, op in enumerate(node.ops))
    if isinstance(node, ast.BoolOp):
        values = [bool(_evaluate(v, env, "bool")) for v in node.values]
        return all(values) if isinstance(node.op, ast.And) else any(values)
    name = node.func.id
    if name == "where":
        c, a, b = node.args
        return _evaluate(a, env) if _evaluate(c, env, "bool") else _evaluate(b, env)
    return np.float64(_NUMPY_FUNCTIONS[name](*[_evaluate(a, env) for a in node.args]))


def _fmt_point(model, x) -> str:
    return ", ".join(f"{v}={float(c):.6g}" for v, c in zip(model.variables, x))


def _require_finite(model: UserModel, field_name: str, where: str, x) -> None:
    f, aux = evaluate_rhs(model, x)
    bad = [i for i in range(model.dim) if not np.isfinite(f[i])]
    if not bad:
        return
    structure = _BY_MODULE[model.module]
    i = bad[0]
    bad_aux = [a for a, v in aux.items() if not np.isfinite(v)]
    lhs = f"{model.variables[i]}'" if model.kind == "map" else f"d{model.variables[i]}/dt"
    msg = (f"the right-hand side is not finite at {where} ({_fmt_point(model, x)}): "
           f"{lhs} = {structure.equations[i].text!r} gives {f[i]}")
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
    if grid is not None:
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


def describe_model(model: Model, params=None) -> str:
    """What `fractaliso models --config` prints: the model as the tool understands it."""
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
    lines.append(f"  observable g = {model.observable}, omega0 = {omega}, horizon T = "
                 f"{model.horizon:g}, window = {model.window}, rtol = {model.rtol:g}, "
                 f"atol = {model.atol:g}")
    if isinstance(model, UserModel):
        if model.start is not None:
            lines.append(f"  start: ({', '.join(repr(v) for v in model.start)})")
        lines.append(f"  compiled from: {model.source_path}")
    return "\n".join(lines)
