"""Build step of pneumo: compile the solver kernel ahead of time into the wheel.

Everything else about the package is in pyproject.toml.  If the ahead-of-time
build fails, the install still succeeds and the kernel is compiled by numba on
first use (about 20 s once, then cached).
"""

import os
import sys

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py


ROOT = os.path.dirname(os.path.abspath(__file__))


class BuildPyWithKernel(build_py):
    """build_py, then the kernel compiled into the built package.

    An editable install (``pip install -e .``) imports the package from ``src``: the
    kernel is compiled in place there, beside its sources (git ignores it).  It is used
    while the kernel's sources are the ones it was compiled from (their hash is built
    in); after an edit numba compiles them until the next install.
    """

    def run(self):
        super().run()
        if os.environ.get("PNEUMO_NO_AOT"):
            return
        if getattr(self, "editable_mode", False):
            target = os.path.join(ROOT, "src", "pneumo", "solvers")
        else:
            target = os.path.join(self.build_lib, "pneumo", "solvers")
        sys.path.insert(0, os.path.join(ROOT, "src"))
        try:
            from pneumo.kernel_entries import ENTRIES
            from pneumo.solvers.aot import build

            build(target, ENTRIES)
        except Exception as exc:  # the JIT path remains: never fail the install for it
            print(f"pneumo: kernel not compiled ahead of time ({type(exc).__name__}: {exc}); "
                  "numba will compile it on first use", file=sys.stderr)


class BinaryDistribution(Distribution):
    """The wheel carries a compiled extension module: tag it for this platform."""

    def has_ext_modules(self):
        return True


setup(cmdclass={"build_py": BuildPyWithKernel}, distclass=BinaryDistribution)
