"""Software in the loop: the generated C, compiled with gcc, in place of the Python step."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pneumo.errors import InputError
from pneumo.export.codegen import Controller, c_files, identifier

#: the flags the issue asks for, and no contraction into fused multiply-adds, so that the
#: C step computes exactly what the Python step computes
GCC_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off", "-fPIC",
             "-shared")


def compile_shared(ctl: Controller, folder: Path) -> Path:
    """Write the C files into ``folder`` and compile them into a shared library."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise InputError("sil", None, "needs gcc (Debian package 'gcc') to compile the "
                         "generated C")
    files = c_files(ctl)
    for name, text in files.items():
        (folder / name).write_text(text)
    source = next(folder / n for n in files if n.endswith(".c"))
    library = folder / f"lib{source.stem}.so"
    proc = subprocess.run([gcc, *GCC_FLAGS, str(source), "-o", str(library), "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"gcc refused the generated C:\n{proc.stderr}")
    return library


def c_step(ctl: Controller) -> tuple[Callable[..., None], tempfile.TemporaryDirectory[str]]:
    """A step with the Python signature ``step(p, s, i, o)`` that runs the compiled C.

    ``p`` is ignored (the C has the parameters baked in); ``s`` is the state array,
    which the C step updates in place as its state struct.
    """
    scratch = tempfile.TemporaryDirectory(prefix="pneumo-sil-")
    lib = ctypes.CDLL(str(compile_shared(ctl, Path(scratch.name))))
    func = getattr(lib, f"pn_{identifier(ctl.name)}_step")
    ptr = ctypes.POINTER(ctypes.c_double)
    func.argtypes = [ptr, ptr, ptr]
    func.restype = None

    def step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        if s.size == 0:
            s = np.zeros(1)
        func(s.ctypes.data_as(ptr), i.ctypes.data_as(ptr), o.ctypes.data_as(ptr))

    return step, scratch
