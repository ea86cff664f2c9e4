"""What the controller reads: the sensor models both control loops share.

Each is a small function of SI floats in the subset that Python and compiled
code run alike, so that the reference loop (:mod:`pneumo.control.loop`) and the
compiled one (:mod:`pneumo.control.scan`) read the same numbers at every scan.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo._jit import jitable
from pneumo.control.noise import next_gaussian


@jitable
def round_half_even(x: float) -> float:
    """``x`` rounded to the nearest integer, halves to the even one, as Python's
    ``round`` does [-]."""
    r = math.floor(x)
    d = x - r
    if d > 0.5 or (d == 0.5 and r - 2.0 * math.floor(0.5 * r) == 1.0):
        return r + 1.0
    return r


@jitable
def quantise(value: float, step: float) -> float:
    """``value`` rounded to a multiple of ``step`` (no rounding when ``step`` is 0).

    Parameters
    ----------
    value : float
        The value [any unit].
    step : float
        The resolution, in the unit of ``value``.
    """
    return value if step <= 0.0 else round_half_even(value / step) * step


@jitable
def measured_position(x: float, resolution: float, noise: float, state: np.ndarray) -> float:
    """A position sensor's reading [m]: Gaussian noise, then the resolution.

    Parameters
    ----------
    x : float
        True position [m].
    resolution : float
        Encoder count or ADC step [m] (0: none).
    noise : float
        Standard deviation of the noise before quantisation [m] (0: none; no number is
        drawn then).
    state : ndarray
        The noise generator's state (:mod:`pneumo.control.noise`).
    """
    if noise > 0.0:
        x += noise * next_gaussian(state)
    return quantise(x, resolution)


@jitable
def measured_pressure(p: float, p0: float, full_scale: float, bits: int, noise: float,
                      state: np.ndarray) -> float:
    """A gauge pressure sensor on an ADC of ``bits`` over 0 to ``full_scale``, as the
    absolute pressure the controller computes from it [Pa].

    ``p_read = p0 + q(min(full_scale, max(0, p + noise z - p0)))``, with ``q`` the
    rounding to ``full_scale / (2^bits - 1)``.

    Parameters
    ----------
    p : float
        True absolute pressure [Pa].
    p0 : float
        Ambient pressure, the sensor's zero [Pa].
    full_scale : float
        Gauge pressure of the ADC's full scale [Pa].
    bits : int
        ADC resolution [-].
    noise : float
        Standard deviation of the noise [Pa] (0: none).
    state : ndarray
        The noise generator's state.
    """
    if noise > 0.0:
        p += noise * next_gaussian(state)
    step = full_scale / (2.0 ** bits - 1.0)
    gauge = min(full_scale, max(0.0, p - p0))
    return p0 + quantise(gauge, step)


@jitable
def held_value(times: np.ndarray, values: np.ndarray, t: float) -> float:
    """The value of a step sequence at ``t`` [s]: the last whose time is at or before
    ``t`` (within 1e-12 s), else the first."""
    value = values[0]
    for k in range(times.size):
        if times[k] <= t + 1e-12:
            value = values[k]
    return value


@jitable
def period_starts(t: float, period: float, scan: float) -> bool:
    """Whether a PWM period of ``period`` [s] starts at the sample instant ``t`` [s] of a
    scan of ``scan`` [s]."""
    phase = t / period
    return abs(phase - round_half_even(phase)) * period < 0.5 * scan
