"""Parsing and checking one expression into a checked tree; checking the model's names.

``ast.parse(text, mode="eval")``, then a walk that admits only the language of
:mod:`.vocabulary` and rejects everything else (attribute access, subscripts, calls of anything
but the allowed functions by name, lambdas, comprehensions, strings, ...) with a
:class:`UserModelError` naming the field (``model.equations.V``), the expression and the
offending token.  No user text is ever passed to ``eval``/``exec``.
"""

from __future__ import annotations

import ast
import keyword
import math
import re
from dataclasses import dataclass

from .errors import UserModelError
from .vocabulary import (
    BINARY,
    BOOLEAN,
    COMPARE,
    CONSTANTS,
    FORBIDDEN,
    FUNCTIONS,
    REJECTED_BINARY,
    UNARY,
)

MAX_EXPRESSION_LENGTH = 20_000
MAX_DEPTH = 200
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_ALLOWED_ARITHMETIC = "allowed: " + " ".join(op.symbol for op in BINARY.values())
_ALLOWED_COMPARISONS = "allowed: " + " ".join(op.symbol for op in COMPARE.values())
_HINT = (f"an expression may use numbers, the model's names, "
         f"{' '.join(op.symbol for op in BINARY.values())}, comparisons, and/or/not, "
         f"{', '.join(CONSTANTS)} and the functions " + ", ".join(FUNCTIONS))


@dataclass
class CheckedExpression:
    """One checked expression: nodes of ``tree`` carry ``_fi_type`` ("num" or "bool")."""

    field: str
    text: str
    tree: ast.expr


def int_literal(node) -> int | None:
    """The value of an integer literal (or its negation), else None."""
    sign = 1
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -1 if isinstance(node.op, ast.USub) else 1
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return sign * node.value
    return None


class _Checker:
    def __init__(self, field: str, text: str, scope: dict[str, str], later: set[str],
                 allow_complex: bool = False):
        self.field, self.text, self.scope, self.later = field, text, scope, later
        self.allow_complex = allow_complex

    def segment(self, node) -> str:
        token = ast.get_source_segment(self.text, node) if hasattr(node, "col_offset") else None
        return token or type(node).__name__

    def fail(self, node, problem: str, hint: str = ""):
        token = self.segment(node)
        if token == self.text:  # the whole expression: quote it once
            msg = f"{problem} in the expression {self.text!r}"
        else:
            msg = f"{problem}: {token!r} in the expression {self.text!r}"
        raise UserModelError(self.field, msg + (f"; {hint}" if hint else ""))

    def fail_modulo(self, node: ast.BinOp):
        variable = (self.field.rpartition(".")[2] if self.field.startswith("model.equations.")
                    else "<variable>")
        period = node.right.value if isinstance(node.right, ast.Constant) else "<period>"
        raise UserModelError(self.field, f"'%' (modulo) is not allowed in the expression "
                             f"{self.text!r}; a map reduces a variable modulo its period "
                             f"through model.moduli: drop the '% {self.segment(node.right)}' "
                             f"and set model.moduli = {{ {variable} = {period} }} (maps only)")

    def _scope_text(self) -> str:
        groups = {}
        for name, kind in self.scope.items():
            groups.setdefault(kind, []).append(name)
        plural = {"variable": "variables", "parameter": "parameters",
                  "auxiliary": "auxiliaries"}
        parts = [f"{plural[kind]} {', '.join(names)}" for kind, names in groups.items()]
        return "names in scope: " + "; ".join([*parts, "constants " + ", ".join(CONSTANTS)])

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

    def operand(self, kind: str, node, depth):
        (self.condition if kind == "bool" else self.number)(node, depth)

    def _visit(self, node, depth) -> str:
        if isinstance(node, ast.Constant):
            value = node.value
            if type(value) is complex and not self.allow_complex:
                self.fail(node, "imaginary numbers are allowed only in an observable", _HINT)
            if type(value) not in (int, float, complex):
                self.fail(node, "only numbers are allowed as constants", _HINT)
            try:
                if not all(math.isfinite(float(v)) for v in _parts(value)):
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
            if isinstance(node.op, ast.Mod):
                self.fail_modulo(node)
            if type(node.op) not in BINARY:
                sym = REJECTED_BINARY.get(type(node.op), type(node.op).__name__)
                hint = "use ** for powers" if sym == "^" else _ALLOWED_ARITHMETIC
                self.fail(node, f"operator {sym!r} is not allowed", hint)
            self.number(node.left, depth)
            self.number(node.right, depth)
            return "num"
        if isinstance(node, ast.UnaryOp):
            if type(node.op) not in UNARY:
                self.fail(node, "operator '~' is not allowed", _ALLOWED_ARITHMETIC)
            kind = UNARY[type(node.op)].operand
            self.operand(kind, node.operand, depth)
            return kind
        if isinstance(node, ast.Compare):
            for op in node.ops:
                if type(op) not in COMPARE:
                    self.fail(node, f"comparison {type(op).__name__!r} is not allowed",
                              _ALLOWED_COMPARISONS)
            for operand in (node.left, *node.comparators):
                self.number(operand, depth)
            return "bool"
        if isinstance(node, ast.BoolOp) and type(node.op) in BOOLEAN:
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
            function = FUNCTIONS[func.id]
            if len(node.args) != function.arity:
                self.fail(node, f"{func.id}() takes {function.arity} argument"
                          f"{'s' if function.arity > 1 else ''}, got {len(node.args)}")
            for kind, a in zip(function.argument_kinds, node.args):
                self.operand(kind, a, depth)
            return "num"
        if isinstance(node, ast.IfExp):
            self.fail(node, "conditional expressions are not allowed",
                      "use where(condition, a, b)")
        what = FORBIDDEN.get(type(node), f"{type(node).__name__} nodes")
        self.fail(node, f"{what} not allowed", _HINT)
        raise AssertionError  # pragma: no cover


def _parts(value) -> tuple:
    return (value.real, value.imag) if type(value) is complex else (value,)


def parse_expression(field: str, text, scope: dict[str, str],
                     later: set[str] | frozenset = frozenset(),
                     allow_complex: bool = False) -> CheckedExpression:
    """Parse and check ``text``; ``scope`` maps the names it may use to their kind.

    ``allow_complex`` admits imaginary literals (``2j``), as an observable may use."""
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
    _Checker(field, text, scope, set(later), allow_complex).visit(tree.body)
    return CheckedExpression(field, text, tree.body)


def check_name(field: str, name, taken: dict[str, str], what: str) -> str:
    """``name`` if it may name a variable, parameter or auxiliary, else UserModelError."""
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
