"""Print a flattened step (see :mod:`pneumo.control.flatten`) as C99 or as Structured Text.

C keeps Python's evaluation exactly: the same operations in the same order on
IEEE doubles (compiled without contraction into fused multiply-adds), ``min``
and ``max`` as Python defines them, so a C step is bit for bit the Python step.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping, Sequence
from typing import ClassVar

from pneumo.control.flatten import ExportError

_C_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMP = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_ST_CMP = {**_CMP, ast.Eq: "=", ast.NotEq: "<>"}


def number(value: float | int) -> str:
    """A literal that reads back as exactly ``value`` (shortest round-trip repr)."""
    text = repr(float(value))
    if "e" in text or "E" in text:
        mantissa, exponent = text.lower().split("e")
        if "." not in mantissa:
            mantissa += ".0"
        return f"{mantissa}e{int(exponent)}"
    return text


def _literal(value: object) -> str:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"not a number: {value!r}")
    return str(value) if isinstance(value, int) else number(value)


class _Emitter:
    """The printing both languages share; subclasses give the spelling."""

    ASSIGN = " = "
    CMP: ClassVar[dict[type[ast.cmpop], str]] = _CMP
    NOT = "!"
    AND, OR = " && ", " || "
    FUNCTIONS: ClassVar[dict[str, str]] = {}

    def subscript(self, array: str, index: object) -> str:
        """An array element: ``array[index]``."""
        return f"{array}[{_literal(index)}]"

    def assign(self, target: str, value: str) -> str:
        return f"{target}{self.ASSIGN}{value};"

    def if_lines(self, test: str, body: list[str], orelse: list[str], indent: str
                 ) -> list[str]:
        raise NotImplementedError

    def ifexp(self, test: str, then: str, otherwise: str) -> str:
        raise NotImplementedError

    def statements(self, body: list[ast.stmt], indent: str) -> list[str]:
        lines: list[str] = []
        for stmt in body:
            if isinstance(stmt, ast.Assign):
                lines.append(indent + self.assign(self.expr(stmt.targets[0]),
                                                  self.expr(stmt.value)))
            elif isinstance(stmt, ast.If):
                lines += self.if_lines(self.expr(stmt.test),
                                       self.statements(stmt.body, indent + "    "),
                                       self.statements(stmt.orelse, indent + "    "), indent)
            else:  # pragma: no cover - flatten admits nothing else
                raise TypeError(type(stmt).__name__)
        return lines

    def expr(self, node: ast.expr) -> str:
        if isinstance(node, ast.Constant):
            # a number in a formula is a double in both languages: Python's 1 / 2 is 0.5,
            # C's and Structured Text's integer 1 / 2 would be 0
            value = node.value
            if isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            return _literal(value)
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Subscript):
            assert isinstance(node.value, ast.Name) and isinstance(node.slice, ast.Constant)
            return self.subscript(node.value.id, node.slice.value)
        if isinstance(node, ast.BinOp):
            return f"({self.expr(node.left)} {_C_OPS[type(node.op)]} {self.expr(node.right)})"
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self.expr(node.operand)})"
            return f"({self.NOT}{self.expr(node.operand)})"
        if isinstance(node, ast.Compare):
            return (f"({self.expr(node.left)} {self.CMP[type(node.ops[0])]} "
                    f"{self.expr(node.comparators[0])})")
        if isinstance(node, ast.BoolOp):
            op = self.AND if isinstance(node.op, ast.And) else self.OR
            return "(" + op.join(self.expr(v) for v in node.values) + ")"
        if isinstance(node, ast.IfExp):
            return self.ifexp(self.expr(node.test), self.expr(node.body),
                              self.expr(node.orelse))
        if isinstance(node, ast.Call):
            assert isinstance(node.func, ast.Name)
            name = self.FUNCTIONS.get(node.func.id, node.func.id)
            return f"{name}({', '.join(self.expr(a) for a in node.args)})"
        raise TypeError(ast.dump(node))  # pragma: no cover


class CEmitter(_Emitter):
    """C99 statements; arrays are ``p``, ``s``, ``i``, ``o`` (``pn_real`` elements)."""

    FUNCTIONS: ClassVar[dict[str, str]] = {"abs": "fabs", "min": "pn_min", "max": "pn_max",
                                           "floor": "floor"}

    def if_lines(self, test: str, body: list[str], orelse: list[str], indent: str
                 ) -> list[str]:
        lines = [f"{indent}if ({test}) {{", *body]
        if orelse:
            lines += [f"{indent}}} else {{", *orelse]
        return [*lines, f"{indent}}}"]

    def ifexp(self, test: str, then: str, otherwise: str) -> str:
        return f"({test} ? {then} : {otherwise})"


class STEmitter(_Emitter):
    """IEC 61131-3 Structured Text statements; each slot of the arrays ``p``, ``s``, ``i``,
    ``o`` is a variable of its own, named in ``slots`` (``slots["p"][k]`` is what
    ``p[k]`` is called, such as ``par_kp``)."""

    ASSIGN = " := "
    CMP: ClassVar[dict[type[ast.cmpop], str]] = _ST_CMP
    NOT = "NOT "
    AND, OR = " AND ", " OR "
    FUNCTIONS: ClassVar[dict[str, str]] = {"abs": "ABS", "min": "MIN", "max": "MAX",
                                           "sqrt": "SQRT", "exp": "EXP"}

    def __init__(self, slots: Mapping[str, Sequence[str]]):
        self.slots = slots

    def subscript(self, array: str, index: object) -> str:
        names = self.slots[array]
        if not isinstance(index, int) or not 0 <= index < len(names):
            raise ExportError(f"{array}[{index}] is not a slot: {array} has {len(names)} "
                              f"({', '.join(names) or 'none'})")
        return names[index]

    def expr(self, node: ast.expr) -> str:
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "floor":
            # IEC 61131-3 has TRUNC (towards zero), not floor: the same for x >= 0, the only
            # values the exporters' stages floor
            return f"DINT_TO_LREAL(TRUNC({self.expr(node.args[0])}))"
        return super().expr(node)

    def if_lines(self, test: str, body: list[str], orelse: list[str], indent: str
                 ) -> list[str]:
        lines = [f"{indent}IF {test} THEN", *body]
        if orelse:
            lines += [f"{indent}ELSE", *orelse]
        return [*lines, f"{indent}END_IF;"]

    def ifexp(self, test: str, then: str, otherwise: str) -> str:
        # SEL(G, IN0, IN1) gives IN1 when G is TRUE (IEC 61131-3, selection functions)
        return f"SEL({test}, {otherwise}, {then})"
