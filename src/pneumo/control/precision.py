"""Running a controller's step in IEEE single precision, as an 8-bit microcontroller does.

avr-gcc's ``double`` is a 32-bit float.  With ``[control] precision = "single"``
the simulated controller computes exactly as the ATmega328P will: its parameters,
state, inputs and outputs are float32 arrays, every operation on them is rounded
to single precision (NumPy's float32 scalars, Python float literals taking their
type), and ``math.sqrt``/``math.exp`` are replaced by single-precision versions.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pneumo.control.interface import with_helpers


class _SingleMath:
    """The ``math`` functions a step may call, rounded to single precision."""

    @staticmethod
    def sqrt(x: Any) -> np.float32:
        """Square root in single precision (IEEE: correctly rounded)."""
        return np.float32(np.sqrt(np.float32(x)))

    @staticmethod
    def exp(x: Any) -> np.float32:
        """Exponential in single precision."""
        return np.float32(np.exp(np.float32(x)))


def single_precision(step: Callable[..., None]) -> Callable[..., None]:
    """``step`` and the helpers it may call (:func:`pneumo.control.interface.step_helper`),
    seeing the single-precision ``math``."""
    clone = with_helpers(step, lambda helper: helper, {"math": _SingleMath})
    clone.single_precision = True  # type: ignore[attr-defined]
    return clone


def is_single(step: Callable[..., None]) -> bool:
    """Whether ``step`` already computes in single precision."""
    return bool(getattr(step, "single_precision", False))
