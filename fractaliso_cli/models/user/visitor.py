"""The one walk over a checked expression, shared by every backend.

:class:`ExpressionFold` folds a checked tree bottom-up: it looks each node up in
:mod:`.vocabulary` and hands the entry and the folded children to one method per kind of node.
A backend (numba source, sympy, NumPy) says what those methods build; none of them walks the
tree itself.  Where a comparison is used as a number (1 or 0) the fold calls
:meth:`bool_as_number`.
"""

from __future__ import annotations

import ast

from .vocabulary import BINARY, BOOLEAN, COMPARE, CONSTANTS, FUNCTIONS, UNARY, Constant


class ExpressionFold:
    """Base of the backends: override the methods below."""

    def __call__(self, node: ast.expr, want: str = "num"):
        value = self.fold(node)
        if want == "num" and node._fi_type == "bool":
            return self.bool_as_number(value)
        return value

    def fold(self, node: ast.expr):
        if isinstance(node, ast.Constant):
            return self.number(node.value)
        if isinstance(node, ast.Name):
            if node.id in CONSTANTS:
                return self.constant(CONSTANTS[node.id])
            return self.name(node.id)
        if isinstance(node, ast.BinOp):
            return self.binary(BINARY[type(node.op)], self(node.left), self(node.right), node)
        if isinstance(node, ast.UnaryOp):
            op = UNARY[type(node.op)]
            return self.unary(op, self(node.operand, op.operand))
        if isinstance(node, ast.Compare):
            return self.compare([COMPARE[type(op)] for op in node.ops],
                                [self(o) for o in (node.left, *node.comparators)])
        if isinstance(node, ast.BoolOp):
            return self.boolean(BOOLEAN[type(node.op)], [self(v, "bool") for v in node.values])
        if isinstance(node, ast.Call):
            function = FUNCTIONS[node.func.id]
            return self.call(function, [self(a, kind) for kind, a in
                                        zip(function.argument_kinds, node.args)])
        raise AssertionError(f"unchecked node {type(node).__name__}")  # pragma: no cover

    def number(self, value: int | float):
        raise NotImplementedError

    def constant(self, constant: Constant):
        raise NotImplementedError

    def name(self, name: str):
        raise NotImplementedError

    def binary(self, op, left, right, node: ast.BinOp):
        raise NotImplementedError

    def unary(self, op, operand):
        raise NotImplementedError

    def compare(self, ops: list, operands: list):
        raise NotImplementedError

    def boolean(self, op, values: list):
        raise NotImplementedError

    def call(self, function, args: list):
        raise NotImplementedError

    def bool_as_number(self, value):
        raise NotImplementedError
