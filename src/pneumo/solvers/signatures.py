"""The numba type signatures of the compiled entry points, for the ahead-of-time build
(:mod:`pneumo.solvers.aot`) and for the closed loop's just-in-time build, which needs
its signature to take the controller as a first-class function."""

from __future__ import annotations

_NET = ("float64[::1], int64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], "
        "float64[:, ::1], float64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], "
        "int64[:, ::1], float64[:, ::1], int64[:, ::1], float64[:, ::1], int64[:, ::1], "
        "float64[:, ::1], float64[::1], float64[:, :, ::1], float64[::1]")
#: a controller's step(p, s, i, o) as a first-class function type
STEP = "void(float64[::1], float64[::1], float64[::1], float64[::1])"
#: the plant's tables: the network's arguments without the runtime inputs
_PLANT = _NET.removesuffix(", float64[::1], float64[:, :, ::1], float64[::1]")
_TABLE = "float64[:, ::1]"
#: what a slice of the closed loop's scans hands on (:data:`pneumo.control.scan.Carry`)
_CARRY = ("int64[::1], float64[::1], float64[::1], int64[::1], float64[::1], float64[::1], "
          "float64[:, ::1]")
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
    "closed_loop": (
        "Tuple((int64, float64, float64[::1], float64[::1], float64[:, ::1], int64[:, ::1], "
        + ", ".join([_TABLE] * 11) + ", float64[::1], float64[:, ::1], float64[:, ::1], "
        "float64[:, ::1], int64[::1]))"
        f"(FunctionType({STEP}), float64[::1], float64[::1], float64[::1], int64[::1], "
        "uint64[::1], float64[::1], float64[::1], float64[::1], float64[::1], "
        "float64[::1], float64[::1], int64[:, ::1], int64[::1], float64[:, :, ::1], "
        "float64[:, ::1], int64[:, ::1], int64[::1], int64[::1], float64[:, ::1], "
        "float64[:, ::1], int64[::1], " + _PLANT + ", " + _CARRY + ")"
    ),
}
