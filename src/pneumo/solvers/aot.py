"""Ahead-of-time compilation of the kernel, run by ``pip install`` (see ``setup.py``).

numba's ``pycc`` compiles the kernel's entry points (:mod:`pneumo.kernel_entries`:
the integrator, the signals pass and the compiled control loop, with every jitable
function they call) into one extension module,
``pneumo/solvers/_kernel_aot*.so``, tagged with the hash of the kernel sources.
A first run then loads machine code instead of compiling for about 20 s.  pycc
is numba's only ahead-of-time path (pending deprecation upstream); when it is
unavailable or fails, the install goes on and the kernel is compiled on first
use instead.
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Callable, Mapping
from typing import Any

MODULE = "_kernel_aot"


def build(output_dir: str, entries: Mapping[str, tuple[Callable[..., Any], str]]) -> str:
    """Compile the kernel's ``entries`` (name: function and numba signature, as
    :data:`pneumo.kernel_entries.ENTRIES` lists them) into ``output_dir``; returns the path
    of the extension module."""
    from pneumo._jit import with_compiled_callees
    from pneumo.solvers.fast import kernel_digest

    # the callees' JIT caches are of no use after the build: keep them out of the sources
    with warnings.catch_warnings(), tempfile.TemporaryDirectory() as scratch:
        warnings.simplefilter("ignore")
        from numba.pycc import CC

        cc = CC(MODULE)
        cc.output_dir = output_dir
        cc.verbose = False
        for name, (function, signature) in entries.items():
            cc.export(name, signature)(with_compiled_callees(function, scratch))
        identity: dict[str, Any] = {}
        exec(f"def kernel_id():\n    return {int(kernel_digest()[:15], 16)}\n", identity)
        cc.export("kernel_id", "int64()")(identity["kernel_id"])
        cc.compile()
    return str(cc.output_file) if hasattr(cc, "output_file") else output_dir
