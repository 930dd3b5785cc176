"""Arithmetic expressions of parameters in spec files (``[define]``, ``[derived]``).

``"2 * 0.6 * 2.5 * (sun.J + ring.J * (19/95)^2)"``: numbers (SI), the qualified names of the
system's parameters (``sun.J``, ``gear.planet1.J``), names given in ``[define]``, ``pi``,
``+ - * / ^`` (``**`` too), parentheses and the functions ``sqrt exp log sin cos tan abs
min max``. An expression becomes a function ``f(P)`` of the parameter symbols, the form
``System(derived=...)`` takes; constant parts are folded in Python floats in the order
written, so the result is the number a Python expression written the same way gives.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import casadi as ca

from workbench.errors import InputError

FUNCTIONS: dict[str, tuple[Callable, Callable]] = {
    "sqrt": (math.sqrt, ca.sqrt),
    "exp": (math.exp, ca.exp),
    "log": (math.log, ca.log),
    "sin": (math.sin, ca.sin),
    "cos": (math.cos, ca.cos),
    "tan": (math.tan, ca.tan),
    "abs": (abs, ca.fabs),
    "min": (min, ca.fmin),
    "max": (max, ca.fmax),
}
CONSTANTS = {"pi": math.pi}
_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "^"}


@dataclass(frozen=True)
class Expression:
    """A parsed expression: its text, its tree and the names it uses."""

    text: str
    tree: ast.expr
    names: tuple[str, ...]

    def __call__(self, P: Mapping, defined: Mapping[str, Expression] | None = None, _seen=()) -> object:
        """The value with the names looked up in ``P`` (parameter symbols) or ``defined``."""
        return _eval(self.tree, P, defined or {}, (*_seen,))


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def parse_expression(text: str) -> Expression:
    """Parse ``text`` (module docstring).

    Raises
    ------
    InputError
        ``expression`` for a syntax error or anything but numbers, names, the operators and
        the listed functions.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("expression", f"expected an expression as a string, got {text!r}")
    try:
        tree = ast.parse(text.replace("^", "**"), mode="eval").body
    except SyntaxError as err:
        raise InputError("expression", f"cannot read '{text}': {err.msg}") from None
    names: list[str] = []

    def check(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not isinstance(node.value, bool):
            return
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            check(node.left)
            check(node.right)
            return
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            check(node.operand)
            return
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS:
            if node.keywords or not node.args:
                raise InputError("expression", f"'{node.func.id}' takes positional arguments only, in '{text}'")
            for a in node.args:
                check(a)
            return
        name = _dotted(node)
        if name is not None:
            if name not in CONSTANTS:
                names.append(name)
            return
        raise InputError(
            "expression",
            f"'{ast.unparse(node)}' is not allowed in '{text}'; use numbers, parameter names, + - * / ^, "
            f"parentheses and {', '.join(FUNCTIONS)}",
        )

    check(tree)
    return Expression(text, tree, tuple(dict.fromkeys(names)))


def _eval(node, P, defined, seen):
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.UnaryOp):
        v = _eval(node.operand, P, defined, seen)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = _eval(node.left, P, defined, seen), _eval(node.right, P, defined, seen)
        op = type(node.op)
        if op is ast.Add:
            return a + b
        if op is ast.Sub:
            return a - b
        if op is ast.Mult:
            return a * b
        if op is ast.Div:
            return a / b
        return a**b
    if isinstance(node, ast.Call):
        args = [_eval(a, P, defined, seen) for a in node.args]
        py, sym = FUNCTIONS[node.func.id]
        return py(*args) if all(isinstance(a, float) for a in args) else sym(*args)
    name = _dotted(node)
    assert name is not None
    if name in CONSTANTS:
        return CONSTANTS[name]
    if name in defined:
        if name in seen:
            raise InputError("expression", f"'{name}' is defined in terms of itself: {' -> '.join((*seen, name))}")
        d = defined[name]
        return _eval(d.tree, P, defined, (*seen, name))
    return P[name]
