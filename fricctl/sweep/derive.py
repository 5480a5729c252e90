r"""Derived fields of a sweep: ``derive: {field: "expression"}``, a value computed per point from others.

A ``link`` copies an axis value; ``derive`` computes one, e.g. LuGre's bristle damping as a damping
ratio ζ of the bristle mode, σ1 = 2ζ√(σ0 m)::

    derive:
      plant.friction.sigma1: "2 * 0.5 * sqrt(plant.friction.sigma0 * plant.mass)"

An expression is arithmetic only: numbers, ``+ - * / **``, parentheses, the functions ``sqrt``, ``exp``,
``log``, ``log10``, ``abs``, ``min``, ``max``, the constant ``pi``, and dotted config fields. A field
takes the point's value: an axis's, a linked or earlier derived field's, else the base config's (after
``set``), else its default. It is parsed with :mod:`ast` and evaluated node by node (never ``eval``):
anything else (attributes of objects, subscripts, calls of other names, keywords) is refused when
the sweep is loaded. Fields are derived in the order written, after the axes and links.
"""

from __future__ import annotations

import ast
import math
import operator

from fricctl.errors import SweepError

_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow}
_UN = {ast.USub: operator.neg, ast.UAdd: operator.pos}
FUNCTIONS = {"sqrt": math.sqrt, "exp": math.exp, "log": math.log, "log10": math.log10, "abs": abs,
             "min": min, "max": max}
CONSTANTS = {"pi": math.pi}


def _dotted(node) -> str | None:
    """``a.b.c`` of a Name/Attribute chain, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


class Expression:
    """One parsed derive expression: ``fields`` it reads, ``evaluate(lookup)`` its value."""

    def __init__(self, text: str, where: str):
        if not isinstance(text, str):
            raise SweepError(f"{where}: expected an expression in quotes, e.g. \"2 * sqrt(plant.friction.sigma0)\"")
        self.text, self.where = text, where
        try:
            self.tree = ast.parse(text.strip(), mode="eval").body
        except SyntaxError as exc:
            raise SweepError(f"{where}: cannot parse {text!r} ({exc.msg})") from None
        self.fields: list[str] = []
        self._check(self.tree)

    def _check(self, node):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise SweepError(f"{self.where}: {node.value!r}: only numbers are allowed in an expression")
        elif isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            self._check(node.left)
            self._check(node.right)
        elif isinstance(node, ast.UnaryOp) and type(node.op) in _UN:
            self._check(node.operand)
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS or node.keywords:
                name = _dotted(node.func) or ast.unparse(node.func)
                raise SweepError(f"{self.where}: {name}(): not an allowed function ({', '.join(FUNCTIONS)})")
            for a in node.args:
                self._check(a)
        elif isinstance(node, ast.Name) and node.id in CONSTANTS:
            pass
        elif (name := _dotted(node)) is not None:
            if name not in self.fields:
                self.fields.append(name)
        else:
            raise SweepError(f"{self.where}: {ast.unparse(node)!r}: not allowed in an expression (numbers, + - * / **, "
                             f"{', '.join(FUNCTIONS)}, pi and dotted config fields)")

    def evaluate(self, lookup) -> float:
        """The value, each field read by ``lookup(dotted) -> number``; a SweepError names a bad value."""

        def ev(node):
            if isinstance(node, ast.Constant):
                return node.value
            if isinstance(node, ast.BinOp):
                return _BIN[type(node.op)](ev(node.left), ev(node.right))
            if isinstance(node, ast.UnaryOp):
                return _UN[type(node.op)](ev(node.operand))
            if isinstance(node, ast.Call):
                return FUNCTIONS[node.func.id](*[ev(a) for a in node.args])
            if isinstance(node, ast.Name) and node.id in CONSTANTS:
                return CONSTANTS[node.id]
            name = _dotted(node)
            v = lookup(name)
            if isinstance(v, str):  # YAML 1.1 reads 1e4 (no dot) as text; the config takes it as a number
                try:
                    v = float(v)
                except ValueError:
                    pass
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SweepError(f"{self.where}: {name} = {v!r} is not a number")
            return v

        try:
            out = ev(self.tree)
        except (ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
            raise SweepError(f"{self.where}: {self.text!r}: {exc}") from None
        return float(out)


def parse_derive(derive, names, at) -> dict:
    """``derive:`` of a sweep file → {target field: :class:`Expression`} (checked, nothing evaluated).

    ``names``: the axis names (a target may not be an axis); ``at(*path)``: the file location of a key."""
    if not derive:
        return {}
    if not isinstance(derive, dict):
        raise SweepError(f"{at('derive')}: derive must map dotted.field: \"expression\"")
    out = {}
    for tgt, text in derive.items():
        tgt = str(tgt)
        if tgt in names:
            raise SweepError(f"{at('derive', tgt)}: derive.{tgt}: is an axis (an axis's values are given, not derived)")
        out[tgt] = Expression(text, f"{at('derive', tgt)}: derive.{tgt}")
    return out


__all__ = ["Expression", "parse_derive", "FUNCTIONS", "CONSTANTS"]
