"""The numba type signatures of the compiled entry points, for the ahead-of-time build
(:mod:`pneumo.solvers.aot`); the plant's part of them, and the controller's step as a
first-class function type, for the compiled loop's (:mod:`pneumo.control.scan`)."""

from __future__ import annotations

import re

_NET = ("float64[::1], int64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], "
        "float64[:, ::1], float64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], "
        "int64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], int64[:, ::1], "
        "float64[:, ::1], float64[::1], float64[:, :, ::1], float64[::1]")
#: a controller's step(p, s, i, o) as a first-class function type
STEP = "void(float64[::1], float64[::1], float64[::1], float64[::1])"
#: the plant's tables: the network's arguments without the runtime inputs
_PLANT = _NET.removesuffix(", float64[::1], float64[:, :, ::1], float64[::1]")
#: the plant's tables by name, with their numba types (the fields of ``PlantArrays``)
PLANT_TYPES = tuple(zip(
    ("gas", "node_i", "node_f", "path_i", "iso_f", "nozzle_f", "pipe_f", "linear_f",
     "piston_i", "piston_f", "poppet_i", "poppet_f", "spear_i", "spear_f", "spool_i",
     "spool_f"), re.findall(r"\w+\[[^\]]*\]", _PLANT), strict=True))
SIGNATURES = {
    "integrate": (
        "Tuple((int64, float64, float64, float64[:, ::1], float64[:, ::1], int64[:, ::1], "
        "float64[:, ::1], int64[::1]))"
        "(float64[::1], int64[::1], float64, float64, float64, int64, int64, float64, "
        "float64[::1], float64, int64, int64, " + _NET + ")"
    ),
    "signals": (
        "UniTuple(float64[:, ::1], 9)(float64[::1], float64[:, ::1], int64[:, ::1], "
        + _NET + ")"
    ),
}
