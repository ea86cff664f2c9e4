"""A controller's step function as one flat body of simple statements, ready to print.

The step functions of :mod:`pneumo.control.controllers` are written in a small
subset of Python (see :mod:`pneumo.control.interface`).  This module reads
their source, inlines the helpers they call (the module's functions and the shared
blocks: :func:`pneumo.control.interface.step_helper`), resolves the module's slot
constants (``P.kp``, ``I.x``: fields of module-level named tuples of ints, or
upper-case int constants such as ``I_X``) to integers, and checks that nothing
outside the subset appears.  The result is a list of statements over four arrays (``p``,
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

from pneumo.control.interface import step_helper

ARRAYS = ("p", "s", "i", "o")
#: the arrays a step reads and never writes (the generated code passes them as const)
READ_ONLY = ("p", "i")
FUNCTIONS = {"abs", "min", "max", "sqrt", "exp"}


class ExportError(ValueError):
    """A step function uses something the exporters cannot translate.

    ``file``, ``line`` and ``function`` say where (the line in the file, not in the
    function); ``reason`` says what is not allowed.  ``str()`` is one line:
    ``FILE:LINE: in FUNCTION: REASON``.
    """

    def __init__(self, reason: str, line: int | None = None, function: str | None = None,
                 file: str | None = None):
        self.reason, self.line, self.function, self.file = reason, line, function, file
        where = ":".join(str(x) for x in (file, line) if x is not None)
        inside = f"in {function}: " if function else ""
        super().__init__(f"{where}: {inside}{reason}" if where else f"{inside}{reason}")

    def at(self, line: int | None, function: str, file: str | None) -> ExportError:
        """The same error placed in ``function`` of ``file`` (the first place kept)."""
        if self.function is not None:
            return self
        return ExportError(self.reason, self.line if self.line is not None else line,
                           function, file)


@dataclass
class Flat:
    """The flattened step: statements (``ast`` nodes), the locals they use, and which of
    those hold truth values (BOOL in Structured Text; the others are floats)."""

    body: list[ast.stmt]
    locals: list[str] = field(default_factory=list)
    bools: frozenset[str] = frozenset()


def flatten(step: Callable[..., None], functions: frozenset[str] = frozenset()) -> Flat:
    """Parse, check and inline ``step``; raises :class:`ExportError` outside the subset.

    ``functions`` adds to :data:`FUNCTIONS` (the exporters' own stages use ``floor``).
    """
    tree = _parse(step)
    args = [a.arg for a in tree.args.args]
    if args != list(ARRAYS) or tree.args.vararg or tree.args.kwarg or tree.args.kwonlyargs:
        raise ExportError(f"a step takes (p, s, i, o), not ({', '.join(args)})",
                          tree.lineno, step.__name__, _file(step))
    inliner = _Inliner(step.__globals__, (step.__name__, _file(step)), FUNCTIONS | functions)
    inliner.assigned.append({n.id for n in ast.walk(tree)
                             if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)})
    body = inliner.statements(tree.body, {})
    names = sorted({n.id for stmt in body for n in ast.walk(stmt)
                    if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)})
    local_names = [n for n in names if n not in ARRAYS]
    return Flat(body, local_names, _truth_values(body, local_names, step))


def check_slots(flat: Flat, sizes: dict[str, int], function: str,
                file: str | None = None) -> None:
    """Refuse an index past the end of its array (``s[S.x]`` with ``S`` of another
    controller, ``p[4]`` of three parameters): the generated C would read past its
    arrays.  ``sizes`` is each array's length, by name."""
    for stmt in flat.body:
        for node in ast.walk(stmt):
            if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) \
                    and node.value.id in sizes and isinstance(node.slice, ast.Constant):
                index, size = node.slice.value, sizes[node.value.id]
                if not isinstance(index, int) or not 0 <= index < size:
                    raise ExportError(f"{node.value.id}[{index!s}] is past the end: the "
                                      f"controller declares {size} slot(s) of "
                                      f"{node.value.id}", None, function, file)


def _is_truth(node: ast.expr, bools: set[str]) -> bool:
    if isinstance(node, ast.Compare | ast.BoolOp) or (
            isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not)):
        return True
    if isinstance(node, ast.IfExp):
        return _is_truth(node.body, bools) and _is_truth(node.orelse, bools)
    return isinstance(node, ast.Name) and node.id in bools


def _truth_values(body: list[ast.stmt], names: list[str], step: Callable[..., None]
                  ) -> frozenset[str]:
    """The locals every assignment gives a truth value (``at_end = a > 0 or b``): BOOL in
    Structured Text, where a variable is one or the other."""
    assigns = [(n.targets[0].id, n.value) for stmt in body for n in ast.walk(stmt)
               if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)]
    bools: set[str] = set()
    while True:  # a local copied from a truth value is one too
        found = {name for name, value in assigns if _is_truth(value, bools)}
        if found <= bools:
            break
        bools |= found
    mixed = sorted({name for name, value in assigns
                    if name in bools and not _is_truth(value, bools)})
    if mixed:
        raise ExportError(f"'{mixed[0]}' is given both a truth value and a number: use two "
                          "variables", None, step.__name__, _file(step))
    return frozenset(n for n in names if n in bools)


def _file(func: Callable[..., Any]) -> str | None:
    code = getattr(func, "__code__", None)
    return code.co_filename if code is not None else None


def _parse(func: Callable[..., Any]) -> ast.FunctionDef:
    """The function's definition, its line numbers those of its file."""
    try:
        lines, first = inspect.getsourcelines(func)
    except (OSError, TypeError):
        raise ExportError("its source cannot be read (define it in a .py file)", None,
                          getattr(func, "__name__", repr(func)), _file(func)) from None
    tree = ast.parse(textwrap.dedent("".join(lines))).body[0]
    if not isinstance(tree, ast.FunctionDef):
        raise ExportError("not a plain function (def, no decorator that replaces it)",
                          first, getattr(func, "__name__", repr(func)), _file(func))
    ast.increment_lineno(tree, first - 1)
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
    def __init__(self, module_globals: dict[str, Any], where: tuple[str, str | None],
                 functions: frozenset[str] | set[str]):
        #: the module namespaces names are resolved in: the step's, then each helper's
        #: being inlined, innermost last
        self.scopes = [module_globals]
        self.functions = functions
        self.counter = 0
        #: the function (and its file) whose statements are being inlined, innermost last
        self.inside = [where]
        #: the names the function being inlined assigns (a helper's are all in its env)
        self.assigned: list[set[str]] = []

    @property
    def globals(self) -> dict[str, Any]:
        """The namespace of the function whose statements are being inlined."""
        return self.scopes[-1]

    # -- statements -------------------------------------------------------------
    def statements(self, body: list[ast.stmt], env: dict[str, ast.expr],
                   result: str | None = None) -> list[ast.stmt]:
        out: list[ast.stmt] = []
        for stmt in _without_docstring(body):
            out.extend(self.statement(stmt, env, result))
        return out

    def statement(self, stmt: ast.stmt, env: dict[str, ast.expr],
                  result: str | None) -> list[ast.stmt]:
        """``stmt`` flattened; an error is placed at its line (the innermost one kept)."""
        try:
            return self._statement(stmt, env, result)
        except ExportError as exc:
            function, file = self.inside[-1]
            raise exc.at(getattr(stmt, "lineno", None) or None, function, file) from None

    def _statement(self, stmt: ast.stmt, env: dict[str, ast.expr],
                   result: str | None) -> list[ast.stmt]:
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1:
            target = stmt.targets[0]
            if isinstance(target, ast.Tuple):
                if not isinstance(stmt.value, ast.Tuple) or \
                        len(stmt.value.elts) != len(target.elts):
                    raise ExportError("unpack only a tuple of equal length")
                stores = {t.id for t in target.elts if isinstance(t, ast.Name)}
                loads = {n.id for v in stmt.value.elts for n in ast.walk(v)
                         if isinstance(n, ast.Name)}
                if stores & loads:
                    raise ExportError("a tuple assignment that reads what it writes")
                out = []
                for t, v in zip(target.elts, stmt.value.elts, strict=True):
                    out += self.statement(ast.Assign([t], v, lineno=stmt.lineno), env, result)
                return out
            if isinstance(stmt.value, ast.Call) and isinstance(stmt.value.func, ast.Name) \
                    and stmt.value.func.id not in self.functions:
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
        raise ExportError(f"{_statement_name(stmt)} is outside the exportable subset "
                          "(assignments, if/elif/else, return in a helper, pass)")

    def target(self, node: ast.expr, env: dict[str, ast.expr]) -> ast.expr:
        if isinstance(node, ast.Name):
            renamed = env.get(node.id)
            if renamed is not None:
                if not isinstance(renamed, ast.Name):
                    raise ExportError(f"assignment to the argument '{node.id}' of a helper")
                return ast.Name(renamed.id, ast.Store())
            return ast.Name(node.id, ast.Store())
        if isinstance(node, ast.Subscript):
            array = self.array(node.value, env)
            if array.id in READ_ONLY:
                raise ExportError(f"assignment to {ast.unparse(node)}: the parameters p and "
                                  "the inputs i are read only (keep values in the state s)")
            return ast.Subscript(array, self.index(node.slice, env), ast.Store())
        raise ExportError(f"cannot assign to {ast.unparse(node)}")

    def inline_call(self, call: ast.Call, target: ast.expr,
                    env: dict[str, ast.expr]) -> list[ast.stmt]:
        assert isinstance(call.func, ast.Name)
        func = step_helper(self.globals, call.func.id)
        if func is None:
            raise ExportError(f"call of '{call.func.id}', which is neither a function of the "
                              "step's module nor a block (pneumo.control.blocks)")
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
        self.inside.append((func.__name__, _file(func)))
        self.assigned.append(set())
        self.scopes.append(func.__globals__)
        try:
            return out + self._inline_body(tree, inner, prefix, target)
        finally:
            self.inside.pop()
            self.assigned.pop()
            self.scopes.pop()

    def _inline_body(self, tree: ast.FunctionDef, inner: dict[str, ast.expr], prefix: str,
                     target: ast.expr) -> list[ast.stmt]:
        out: list[ast.stmt] = []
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

    def slot(self, node: ast.Attribute) -> int:
        """The int of ``NAME.field``, a field of a module-level named tuple of ints."""
        owner = self.globals.get(node.value.id) if isinstance(node.value, ast.Name) else None
        if not (isinstance(owner, tuple) and hasattr(owner, "_fields")
                and all(isinstance(v, int) and not isinstance(v, bool) for v in owner)):
            raise ExportError(f"{ast.unparse(node)}: only a field of a module-level slots(...) "
                              "tuple (such as P.kp, I.x) may be read with a dot")
        if node.attr not in owner._fields:
            raise ExportError(f"{ast.unparse(node)}: {ast.unparse(node.value)} has no slot "
                              f"'{node.attr}'; its slots: {', '.join(owner._fields)}")
        return int(getattr(owner, node.attr))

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
            if node.id not in self.assigned[-1]:
                raise ExportError(f"reads '{node.id}', which is not a local variable (only "
                                  "slots(...) fields and upper-case int constants of the "
                                  "module may be read: make other values parameters)")
            return ast.Name(node.id, ast.Load())
        if isinstance(node, ast.Attribute):
            return ast.Constant(self.slot(node))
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
            if name not in self.functions or node.keywords:
                raise ExportError(f"call of {ast.unparse(node.func)}: only "
                                  f"{', '.join(sorted(self.functions))} and helpers (the "
                                  "module's functions, blocks; as a whole assignment) are "
                                  "exportable")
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


def _statement_name(stmt: ast.stmt) -> str:
    """What a statement is, in the words of the language reference."""
    names = {ast.For: "a for loop", ast.While: "a while loop", ast.Return: "return in a step",
             ast.Expr: "an expression statement (a call whose result is dropped?)",
             ast.Import: "import", ast.ImportFrom: "import", ast.With: "with",
             ast.Try: "try", ast.FunctionDef: "a nested def", ast.Global: "global",
             ast.Assign: "a chained assignment", ast.AnnAssign: "an annotated assignment",
             ast.Raise: "raise", ast.Assert: "assert", ast.Delete: "del"}
    return names.get(type(stmt), type(stmt).__name__)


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
