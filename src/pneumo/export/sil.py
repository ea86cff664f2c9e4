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
from pneumo.export.solenoids import STAGE_P, STAGE_S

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

    The C state struct (state, tunable parameters, the solenoid stage's settings and
    state: all ``pn_real``) is one buffer of doubles; every call copies ``p`` into its
    parameters (so the C computes with the parameters it is given, as a tuned PLC would)
    and ``s`` in and out of its state.
    """
    scratch = tempfile.TemporaryDirectory(prefix="pneumo-sil-")
    lib = ctypes.CDLL(str(compile_shared(ctl, Path(scratch.name))))
    base = f"pn_{identifier(ctl.name)}"
    func = getattr(lib, f"{base}_step")
    ptr = ctypes.POINTER(ctypes.c_double)
    func.argtypes = [ptr, ptr, ptr]
    func.restype = None
    init = getattr(lib, f"{base}_init")
    init.argtypes = [ptr]
    init.restype = None
    n_s, n_p = max(1, len(ctl.states)), max(1, len(ctl.params))
    state = np.zeros(n_s + n_p + len(STAGE_P) + len(STAGE_S))
    init(state.ctypes.data_as(ptr))

    def step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        state[:len(s)] = s
        state[n_s:n_s + len(p)] = p
        func(state.ctypes.data_as(ptr), i.ctypes.data_as(ptr), o.ctypes.data_as(ptr))
        s[:] = state[:len(s)]

    return step, scratch


def c_solenoids(ctl: Controller) -> tuple[Callable[[np.ndarray, np.ndarray], tuple[
        np.ndarray, float]], tempfile.TemporaryDirectory[str]]:
    """The compiled solenoid stage: ``stage(i, o)`` gives the coils (bool) and the on-time
    [s], its state kept from call to call, its settings the scenario's."""
    scratch = tempfile.TemporaryDirectory(prefix="pneumo-sil-")
    lib = ctypes.CDLL(str(compile_shared(ctl, Path(scratch.name))))
    base = f"pn_{identifier(ctl.name)}"
    ptr = ctypes.POINTER(ctypes.c_double)
    init = getattr(lib, f"{base}_init")
    init.argtypes = [ptr]
    func = getattr(lib, f"{base}_solenoids")
    func.argtypes = [ptr, ptr, ptr, ctypes.POINTER(ctypes.c_bool)]
    func.restype = ctypes.c_double
    n_s, n_p = max(1, len(ctl.states)), max(1, len(ctl.params))
    state = np.zeros(n_s + n_p + len(STAGE_P) + len(STAGE_S))
    init(state.ctypes.data_as(ptr))
    coil = (ctypes.c_bool * max(1, len(ctl.stage.coils)))()

    def stage(i: np.ndarray, o: np.ndarray) -> tuple[np.ndarray, float]:
        i, o = np.ascontiguousarray(i, dtype=float), np.ascontiguousarray(o, dtype=float)
        on = func(state.ctypes.data_as(ptr), i.ctypes.data_as(ptr), o.ctypes.data_as(ptr),
                  coil)
        return np.array(coil[:len(ctl.stage.coils)], dtype=bool), float(on)

    return stage, scratch
