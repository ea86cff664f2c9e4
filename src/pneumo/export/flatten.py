"""A controller's step function as one flat body of simple statements, ready to print.

The step functions of :mod:`pneumo.control.controllers` are written in a small
subset of Python (see :mod:`pneumo.control.interface`).  This module reads
their source, inlines the helper functions they call, resolves the module's
index constants (``I_X``, ``O_A``) to integers, and checks that nothing outside
the subset appears.  The result is a list of statements over four arrays (``p``,
``s``, ``i``, ``o``) and float locals that :mod:`pneumo.export.emit` prints as C99
or as IEC 61131-3 Structured Text.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

ARRAYS = ("p", "s", "i", "o")
FUNCTIONS = {"abs", "min", "max", "sqrt", "exp"}


class ExportError(ValueError):
    """A step function uses something the exporters cannot translate."""


@dataclass
class Flat:
    """The flattened step: statements (``ast`` nodes) and the float locals they use."""

    body: list[ast.stmt]
    locals: list[str] = field(default_factory=list)


def flatten(step: Callable[..., None]) -> Flat:
    """Parse, check and inline ``step``; raises :class:`ExportError` outside the subset."""
    tree = _parse(step)
    args = [a.arg for a in tree.args.args]
    if args != list(ARRAYS):
        raise ExportError(f"{step.__name__}: a step takes (p, s, i, o), not ({', '.join(args)})")
    inliner = _Inliner(step.__globals__)
    body = inliner.statements(tree.body, {})
    names = sorted({n.id for stmt in body for n in ast.walk(stmt)
                    if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)})
    return Flat(body, [n for n in names if n not in ARRAYS])


def _parse(func: Callable[..., Any]) -> ast.FunctionDef:
    source = textwrap.dedent(inspect.getsource(func))
    tree = ast.parse(source).body[0]
    if not isinstance(tree, ast.FunctionDef):
        raise ExportError(f"{func.__name__} is not a plain function")
    return tree


def _without_docstring(body: list[ast.stmt]) -> list[ast.stmt]:
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        return body[1:]
    return body


def _structured(body: list[ast.stmt]) -> list[ast.stmt]:
    """Turn early returns into if/else: ``if c: ...; return a`` then ``rest`` becomes
    ``if c: ...; return a  else: rest``, so every path ends in one return."""
    out: list[ast.stmt] = []
    for k, stmt in enumerate(body):
        if isinstance(stmt, ast.If) and stmt.body and isinstance(stmt.body[-1], ast.Return) \
                and not stmt.orelse and k + 1 < len(body):
            rest = _structured(body[k + 1:])
            out.append(ast.If(stmt.test, _structured(stmt.body), rest))
            return out
        if isinstance(stmt, ast.If):
            stmt = ast.If(stmt.test, _structured(stmt.body), _structured(stmt.orelse))
        out.append(stmt)
    return out


class _Inliner:
    def __init__(self, module_globals: dict[str, Any]):
        self.globals = module_globals
        self.counter = 0

    # -- statements -------------------------------------------------------------
    def statements(self, body: list[ast.stmt], env: dict[str, ast.expr],
                   result: str | None = None) -> list[ast.stmt]:
        out: list[ast.stmt] = []
        for stmt in _without_docstring(body):
            out.extend(self.statement(stmt, env, result))
        return out

    def statement(self, stmt: ast.stmt, env: dict[str, ast.expr],
                  result: str | None) -> list[ast.stmt]:
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1:
            target = stmt.targets[0]
            if isinstance(target, ast.Tuple):
                if not isinstance(stmt.value, ast.Tuple) or \
                        len(stmt.value.elts) != len(target.elts):
                    raise ExportError(f"line {stmt.lineno}: unpack only a tuple of equal length")
                stores = {t.id for t in target.elts if isinstance(t, ast.Name)}
                loads = {n.id for v in stmt.value.elts for n in ast.walk(v)
                         if isinstance(n, ast.Name)}
                if stores & loads:
                    raise ExportError(f"line {stmt.lineno}: a tuple assignment that reads "
                                      "what it writes")
                out = []
                for t, v in zip(target.elts, stmt.value.elts, strict=True):
                    out += self.statement(ast.Assign([t], v, lineno=stmt.lineno), env, result)
                return out
            if isinstance(stmt.value, ast.Call) and isinstance(stmt.value.func, ast.Name) \
                    and stmt.value.func.id not in FUNCTIONS:
                return self.inline_call(stmt.value, self.target(target, env), env)
            return [ast.Assign([self.target(target, env)], self.expr(stmt.value, env),
                               lineno=stmt.lineno)]
        if isinstance(stmt, ast.AugAssign):
            value = ast.BinOp(_load(stmt.target), stmt.op, stmt.value)
            return self.statement(ast.Assign([stmt.target], value, lineno=stmt.lineno), env,
                                  result)
        if isinstance(stmt, ast.If):
            return [ast.If(self.expr(stmt.test, env), self.statements(stmt.body, env, result),
                           self.statements(stmt.orelse, env, result))]
        if isinstance(stmt, ast.Return) and result is not None and stmt.value is not None:
            return [ast.Assign([ast.Name(result, ast.Store())], self.expr(stmt.value, env),
                               lineno=stmt.lineno)]
        if isinstance(stmt, ast.Pass):
            return []
        raise ExportError(f"line {getattr(stmt, 'lineno', '?')}: {type(stmt).__name__} is "
                          "outside the exportable subset")

    def target(self, node: ast.expr, env: dict[str, ast.expr]) -> ast.expr:
        if isinstance(node, ast.Name):
            renamed = env.get(node.id)
            if renamed is not None:
                if not isinstance(renamed, ast.Name):
                    raise ExportError(f"assignment to the argument '{node.id}' of a helper")
                return ast.Name(renamed.id, ast.Store())
            return ast.Name(node.id, ast.Store())
        if isinstance(node, ast.Subscript):
            return ast.Subscript(self.array(node.value, env), self.index(node.slice, env),
                                 ast.Store())
        raise ExportError(f"cannot assign to {ast.dump(node)}")

    def inline_call(self, call: ast.Call, target: ast.expr,
                    env: dict[str, ast.expr]) -> list[ast.stmt]:
        assert isinstance(call.func, ast.Name)
        func = self.globals.get(call.func.id)
        if func is None or not inspect.isfunction(func):
            raise ExportError(f"call of '{call.func.id}', which is not a helper of the module")
        tree = _parse(func)
        params = [a.arg for a in tree.args.args]
        if len(params) != len(call.args) or call.keywords:
            raise ExportError(f"call of {call.func.id}: give every argument by position")
        self.counter += 1
        prefix = f"{call.func.id.lstrip('_')}{self.counter}_"
        inner: dict[str, ast.expr] = {}
        out: list[ast.stmt] = []
        for name, arg in zip(params, call.args, strict=True):
            value = self.expr(arg, env) if not _is_array(arg, env) else self.array(arg, env)
            if (isinstance(value, ast.Name) and value.id in ARRAYS) or isinstance(value,
                                                                                ast.Constant):
                inner[name] = value
            else:
                local = f"{prefix}{name}"
                out.append(ast.Assign([ast.Name(local, ast.Store())], value, lineno=0))
                inner[name] = ast.Name(local, ast.Load())
        body = _structured(_without_docstring(tree.body))
        locals_ = {n.id for stmt in body for n in ast.walk(stmt)
                   if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
        for name in locals_ - set(inner):
            inner[name] = ast.Name(f"{prefix}{name}", ast.Load())
        result = f"{prefix}result"
        out += self.statements(body, inner, result)
        out.append(ast.Assign([target], ast.Name(result, ast.Load()), lineno=0))
        return out

    # -- expressions ------------------------------------------------------------
    def array(self, node: ast.expr, env: dict[str, ast.expr]) -> ast.Name:
        if isinstance(node, ast.Name):
            bound = env.get(node.id, node)
            name = bound.id if isinstance(bound, ast.Name) else node.id
            if name in ARRAYS:
                return ast.Name(name, ast.Load())
        raise ExportError(f"only the arrays p, s, i, o can be indexed, not {ast.unparse(node)}")

    def index(self, node: ast.expr, env: dict[str, ast.expr]) -> ast.Constant:
        value = self.expr(node, env)
        if isinstance(value, ast.Constant) and isinstance(value.value, int) \
                and not isinstance(value.value, bool):
            return value
        raise ExportError(f"an index must be a constant, not {ast.unparse(node)}")

    def expr(self, node: ast.expr, env: dict[str, ast.expr]) -> ast.expr:
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float) \
                and not isinstance(node.value, bool):
            return node
        if isinstance(node, ast.Name):
            if node.id in env:
                return env[node.id]
            if node.id in ARRAYS:
                raise ExportError(f"the array '{node.id}' can only be indexed")
            constant = self.globals.get(node.id)
            if isinstance(constant, int) and not isinstance(constant, bool) \
                    and node.id.isupper():
                return ast.Constant(constant)
            return ast.Name(node.id, ast.Load())
        if isinstance(node, ast.Subscript):
            return ast.Subscript(self.array(node.value, env), self.index(node.slice, env),
                                 ast.Load())
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub | ast.Mult |
                                                      ast.Div):
            return ast.BinOp(self.expr(node.left, env), node.op, self.expr(node.right, env))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.Not):
            return ast.UnaryOp(node.op, self.expr(node.operand, env))
        if isinstance(node, ast.Compare):
            pairs = zip([node.left, *node.comparators[:-1]], node.comparators, strict=True)
            parts: list[ast.expr] = [ast.Compare(self.expr(a, env), [op], [self.expr(b, env)])
                                     for (a, b), op in zip(pairs, node.ops, strict=True)]
            return parts[0] if len(parts) == 1 else ast.BoolOp(ast.And(), parts)
        if isinstance(node, ast.BoolOp):
            return ast.BoolOp(node.op, [self.expr(v, env) for v in node.values])
        if isinstance(node, ast.IfExp):
            return ast.IfExp(self.expr(node.test, env), self.expr(node.body, env),
                             self.expr(node.orelse, env))
        if isinstance(node, ast.Call):
            name = _function_name(node.func)
            if name not in FUNCTIONS or node.keywords:
                raise ExportError(f"call of {ast.unparse(node.func)}: only "
                                  f"{', '.join(sorted(FUNCTIONS))} and the module's helpers "
                                  "(as a whole assignment) are exportable")
            args = [self.expr(a, env) for a in node.args]
            if name in ("min", "max"):
                if len(args) < 2:
                    raise ExportError(f"{name} of fewer than two values")
                folded = args[0]
                for a in args[1:]:
                    folded = ast.Call(ast.Name(name, ast.Load()), [folded, a], [])
                return folded
            if len(args) != 1:
                raise ExportError(f"{name} takes one argument")
            return ast.Call(ast.Name(name, ast.Load()), args, [])
        raise ExportError(f"{ast.unparse(node)} is outside the exportable subset")


def _function_name(func: ast.expr) -> str:
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) \
            and func.value.id == "math":
        return func.attr
    return ast.unparse(func)


def _is_array(node: ast.expr, env: dict[str, ast.expr]) -> bool:
    if not isinstance(node, ast.Name):
        return False
    target = env.get(node.id, node)
    return isinstance(target, ast.Name) and target.id in ARRAYS


def _load(node: ast.expr) -> ast.expr:
    if isinstance(node, ast.Name):
        return ast.Name(node.id, ast.Load())
    if isinstance(node, ast.Subscript):
        return ast.Subscript(node.value, node.slice, ast.Load())
    raise ExportError(f"cannot read {ast.dump(node)}")
