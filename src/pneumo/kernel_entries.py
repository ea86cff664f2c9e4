"""The compiled kernel's entry points, by name: each one's function and numba signature.

The solvers (:mod:`pneumo.solvers.fast`) and the compiled loop
(:mod:`pneumo.control.compiled`) each compile their own entry on first use; the
ahead-of-time build (:mod:`pneumo.solvers.aot`, run by ``setup.py``) compiles all of
them from this table into one extension module, where they are found by these names.
It sits above both layers, so that neither imports the other's entries.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from pneumo.control import scan
from pneumo.solvers import kernel, rodas
from pneumo.solvers.signatures import SIGNATURES


class Entry(NamedTuple):
    """A compiled entry point: the plain function and its numba signature."""

    function: Callable[..., Any]
    signature: str


#: every entry point of the kernel, by the name it is compiled and found under
ENTRIES: dict[str, Entry] = {
    "integrate": Entry(rodas.integrate_flat, SIGNATURES["integrate"]),
    "signals": Entry(kernel.signals_flat, SIGNATURES["signals"]),
    "closed_loop": Entry(scan.closed_loop_flat, scan.SIGNATURE),
}
