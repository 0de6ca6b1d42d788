"""The expression language of user-defined models: every operator, function and constant.

Each entry spells one operation for every backend: how the checker admits it, how it is
printed as numba source (:mod:`.lowering`), evaluated with NumPy (:mod:`.evaluate`) and
differentiated with sympy (:mod:`.symbolic`, by the name of a sympy object there).  Adding an
operation to the language is adding one entry here.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Operator:
    """An operator written with a symbol; ``node`` is its ast class (``ast.Add``)."""

    symbol: str
    node: type
    numpy: Callable
    sympy: str | Callable  # a name in symbolic.namespace(), or a function of sympy objects
    operand: str = "num"  # what a unary operator's operand is: "num" or "bool"


@dataclass(frozen=True)
class Function:
    """A function called by name; ``code`` is its numba spelling, or a function of the
    arguments' ast nodes giving the node that computes it."""

    name: str
    arity: int
    numpy: Callable
    sympy: str
    code: str | Callable
    conditions: int = 0  # how many leading arguments are conditions (comparisons)

    @property
    def argument_kinds(self) -> tuple[str, ...]:
        return ("bool",) * self.conditions + ("num",) * (self.arity - self.conditions)


@dataclass(frozen=True)
class Constant:
    value: float
    sympy: str


def _where_code(c, a, b):
    return ast.IfExp(test=c, body=a, orelse=b)


def _where_numpy(c, a, b):
    return a if c else b


BINARY: dict[type, Operator] = {op.node: op for op in (
    Operator("+", ast.Add, np.add, operator.add),
    Operator("-", ast.Sub, np.subtract, operator.sub),
    Operator("*", ast.Mult, np.multiply, operator.mul),
    Operator("/", ast.Div, np.divide, operator.truediv),
    Operator("**", ast.Pow, np.power, operator.pow),
)}
UNARY: dict[type, Operator] = {op.node: op for op in (
    Operator("-", ast.USub, np.negative, operator.neg),
    Operator("+", ast.UAdd, np.positive, operator.pos),
    Operator("not", ast.Not, np.logical_not, "Not", operand="bool"),
)}
COMPARE: dict[type, Operator] = {op.node: op for op in (
    Operator("<", ast.Lt, np.less, "Lt"),
    Operator("<=", ast.LtE, np.less_equal, "Le"),
    Operator(">", ast.Gt, np.greater, "Gt"),
    Operator(">=", ast.GtE, np.greater_equal, "Ge"),
    Operator("==", ast.Eq, np.equal, "Eq"),
    Operator("!=", ast.NotEq, np.not_equal, "Ne"),
)}
BOOLEAN: dict[type, Operator] = {op.node: op for op in (
    Operator("and", ast.And, all, "And"),
    Operator("or", ast.Or, any, "Or"),
)}

FUNCTIONS: dict[str, Function] = {f.name: f for f in (
    Function("sin", 1, np.sin, "sin", "_math.sin"),
    Function("cos", 1, np.cos, "cos", "_math.cos"),
    Function("tan", 1, np.tan, "tan", "_math.tan"),
    Function("tanh", 1, np.tanh, "tanh", "_vmath.tanh"),
    Function("sinh", 1, np.sinh, "sinh", "_vmath.sinh"),
    Function("cosh", 1, np.cosh, "cosh", "_vmath.cosh"),
    Function("exp", 1, np.exp, "exp", "_vmath.exp"),
    Function("log", 1, np.log, "log", "_vmath.log"),
    Function("log1p", 1, np.log1p, "log1p", "_math.log1p"),
    Function("expm1", 1, np.expm1, "expm1", "_vmath.expm1"),
    Function("sqrt", 1, np.sqrt, "sqrt", "_math.sqrt"),
    Function("abs", 1, np.abs, "abs", "_math.fabs"),
    Function("arcsin", 1, np.arcsin, "asin", "_math.asin"),
    Function("arccos", 1, np.arccos, "acos", "_math.acos"),
    Function("arctan", 1, np.arctan, "atan", "_math.atan"),
    Function("arctan2", 2, np.arctan2, "atan2", "_math.atan2"),
    Function("minimum", 2, np.minimum, "minimum", "_minimum"),
    Function("maximum", 2, np.maximum, "maximum", "_maximum"),
    Function("where", 3, _where_numpy, "where", _where_code, conditions=1),
)}
"""``where(c, a, b)`` is a if c else b; ``minimum``/``maximum`` of two values."""

CONSTANTS: dict[str, Constant] = {"pi": Constant(math.pi, "pi"), "e": Constant(math.e, "E")}

REJECTED_BINARY = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitAnd: "&",
                   ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
FORBIDDEN = {
    ast.Attribute: "attribute access", ast.Subscript: "subscripts", ast.Slice: "slices",
    ast.Lambda: "lambda functions", ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions", ast.DictComp: "comprehensions",
    ast.GeneratorExp: "generator expressions", ast.List: "lists", ast.Tuple: "tuples",
    ast.Set: "sets", ast.Dict: "dicts", ast.Starred: "starred arguments",
    ast.NamedExpr: "assignment expressions (:=)", ast.JoinedStr: "f-strings",
    ast.FormattedValue: "f-strings", ast.Await: "await", ast.Yield: "yield",
    ast.YieldFrom: "yield",
}
