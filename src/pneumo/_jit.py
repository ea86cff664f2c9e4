"""The one place that decides how physics and kernel functions are compiled.

Physics and kernel functions are written in the subset of Python that numba
compiles (floats and arrays, no objects) and marked with :func:`jitable`.
They stay plain Python functions: the reference solver path calls them as
they are.  :func:`compile_graph` makes the fast path: it compiles a function
and, first, every jitable function it calls, each once, each cached on disk.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., object])

_JITABLE: set[int] = set()
_ALLOCATES: set[int] = set()
_COMPILED: dict[tuple[str, str], Any] = {}


def jitable(func: F) -> F:
    """Mark ``func`` as part of the compiled kernel; it is returned unchanged."""
    _JITABLE.add(id(func))
    return func


def allocating(func: F) -> F:
    """Mark a jitable ``func`` that creates arrays.

    Every other kernel function is compiled without numba's reference counting:
    it only reads and writes the arrays it is given, and skipping the atomic
    count updates on each of its many array arguments makes every call cheaper.
    """
    _JITABLE.add(id(func))
    _ALLOCATES.add(id(func))
    return func


def compile_graph(func: Callable[..., Any], cache_dir: str | None = None,
                  entry: bool = True, signature: str | None = None) -> Any:
    """numba-compiled version of ``func`` whose calls go to compiled callees.

    Each jitable function becomes its own numba dispatcher (compiled once per
    signature and cached), with its global names rebound to the compiled
    versions of the jitable functions it calls.
    """
    import numba

    key = (func.__module__, func.__qualname__)
    if key in _COMPILED:
        return _COMPILED[key]
    clone = with_compiled_callees(func, cache_dir)
    config: Any = numba.config
    previous = config.CACHE_DIR
    if cache_dir is not None:
        config.CACHE_DIR = cache_dir
    try:
        # an entry point returns new arrays to Python; so do allocating callees.
        # NumPy's error model: a division by zero gives inf or nan, which the step
        # control rejects, instead of an exception out of compiled code
        counted = entry or id(func) in _ALLOCATES
        options: dict[str, Any] = {"cache": True, "nogil": True, "_nrt": counted,
                                   "error_model": "numpy"}
        dispatcher = (numba.njit(signature, **options)(clone) if signature is not None
                      else numba.njit(**options)(clone))
    finally:
        config.CACHE_DIR = previous
    # a recursive reference to itself must resolve to the compiled version too
    clone.__globals__[func.__name__] = dispatcher
    _COMPILED[key] = dispatcher
    return dispatcher


def with_compiled_callees(func: Callable[..., Any], cache_dir: str | None = None) -> Any:
    """A copy of ``func`` whose global names of jitable callees are their compiled versions.

    numba resolves a function's globals when it compiles it, so the copy compiles
    against the callees' dispatchers while ``func`` itself stays plain Python.
    """
    namespace = dict(func.__globals__)
    for name in func.__code__.co_names:
        callee = func.__globals__.get(name)
        if callable(callee) and id(callee) in _JITABLE and callee is not func:
            namespace[name] = compile_graph(callee, cache_dir, entry=False)
    return rebound(func, namespace)


def rebound(func: Any, namespace: dict[str, Any]) -> Any:
    """A copy of the function ``func`` that reads its globals from ``namespace`` (its
    name, module, qualified name and docstring kept, so numba caches it as ``func``)."""
    clone = types.FunctionType(
        func.__code__, namespace, func.__name__, func.__defaults__, func.__closure__
    )
    clone.__module__ = func.__module__
    clone.__qualname__ = func.__qualname__
    clone.__doc__ = func.__doc__
    return clone
