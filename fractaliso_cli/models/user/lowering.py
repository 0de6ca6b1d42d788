"""Lowering a checked expression to numba source, operation for operation as written.

The printed tree is the checked one (so the same operations in the same order: a model typed
as in a built-in's source gives the same floating-point numbers), with constants, function
names and ``where`` spelled for numba; printed by ``ast.unparse`` (minimal parentheses) and
checked to parse back to that tree.
"""

from __future__ import annotations

import ast

from .checking import int_literal
from .visitor import ExpressionFold

INT_EXPONENT_MAX = 2 ** 31


class _Lowering(ExpressionFold):
    def number(self, value):
        return ast.Constant(float(value))

    def constant(self, constant):
        return ast.Constant(constant.value)

    def name(self, name):
        return ast.Name(name, ast.Load())

    def binary(self, op, left, right, node):
        n = int_literal(node.right)
        if op.node is ast.Pow and n is not None and abs(n) <= INT_EXPONENT_MAX:
            # an integer power: numba multiplies (x ** 2 is x * x, as written by hand)
            right = ast.Constant(n) if n >= 0 else ast.UnaryOp(ast.USub(), ast.Constant(-n))
        return ast.BinOp(left, op.node(), right)

    def unary(self, op, operand):
        return ast.UnaryOp(op.node(), operand)

    def compare(self, ops, operands):
        return ast.Compare(operands[0], [op.node() for op in ops], operands[1:])

    def boolean(self, op, values):
        return ast.BoolOp(op.node(), values)

    def call(self, function, args):
        if callable(function.code):
            return function.code(*args)
        module, _, attr = function.code.rpartition(".")
        func = (ast.Attribute(ast.Name(module, ast.Load()), attr, ast.Load()) if module
                else ast.Name(attr, ast.Load()))
        return ast.Call(func, args, [])

    def bool_as_number(self, value):
        return ast.IfExp(test=value, body=ast.Constant(1.0), orelse=ast.Constant(0.0))


def kernel_code(node: ast.expr) -> str:
    """numba source of a checked expression."""
    tree = ast.fix_missing_locations(ast.Expression(_Lowering()(node)))
    text = ast.unparse(tree)
    if ast.dump(ast.parse(text, mode="eval")) != ast.dump(tree):  # pragma: no cover
        raise AssertionError(f"generated code does not round-trip: {text}")
    return text
