"""Blocks that controllers share: small functions in the step's subset, declared once.

A controller's step may call the functions of its own module and the functions marked
with :func:`pneumo.control.interface.block` (:func:`pneumo.control.interface.
step_helper` decides, for the compiled loop, single precision and the exporters
alike).  These are the blocks the built-in controllers share; a controller of one's
own may call them too (``from pneumo.control.blocks import filtered_rate``).  Each
takes its states as slots of the step's state array, so that the step keeps every
state it has by name.
"""

from __future__ import annotations

import numpy as np

from pneumo.control.interface import block


@block
def filtered_rate(s: np.ndarray, k_prev: int, k_rate: int, value: float, first: bool,
                  tau: float, dt: float) -> float:
    """First-order filtered difference of ``value`` over ``tau`` [s], per second.

    ``r_k = r_(k-1) + dt/(tau + dt) ((value_k - value_(k-1))/dt - r_(k-1))``; the last
    value and the rate are the states at the slots ``k_prev`` and ``k_rate`` (0 and the
    value itself on the ``first`` scan).

    Parameters
    ----------
    s : ndarray
        The step's state array.
    k_prev, k_rate : int
        Slots of the last value and of the rate.
    value : float
        This scan's value [any unit].
    first : bool
        Whether this is the first scan.
    tau : float
        Filter time constant [s].
    dt : float
        Scan period [s].
    """
    if first:
        s[k_prev] = value
        s[k_rate] = 0.0
        return 0.0
    s[k_rate] = s[k_rate] + dt / (tau + dt) * ((value - s[k_prev]) / dt - s[k_rate])
    s[k_prev] = value
    return s[k_rate]


@block
def speed_estimate(p_tau: float, s: np.ndarray, k_x: int, k_v: int, k_init: int,
                   x: float, dt: float) -> float:
    """Filtered difference of the measured position [m/s].

    ``v_k = v_(k-1) + alpha ((x_k - x_(k-1))/dt - v_(k-1))``, ``alpha = dt/(tau + dt)``;
    updates the states at the slots ``k_x`` (last position), ``k_v`` (the estimate) and
    ``k_init`` (1 once set; the first scan gives 0).

    Parameters
    ----------
    p_tau : float
        Filter time constant [s].
    s : ndarray
        The step's state array.
    k_x, k_v, k_init : int
        Slots of the last position, of the estimate and of the flag.
    x : float
        Measured position [m].
    dt : float
        Scan period [s].
    """
    if s[k_init] == 0.0:
        s[k_init] = 1.0
        s[k_x] = x
        s[k_v] = 0.0
        return 0.0
    raw = (x - s[k_x]) / dt
    alpha = dt / (p_tau + dt)
    s[k_v] = s[k_v] + alpha * (raw - s[k_v])
    s[k_x] = x
    return s[k_v]


@block
def chamber_gain(x: float, a_cap: float, a_ann: float, stroke: float, v_a0: float,
                 v_b0: float) -> float:
    """How fast a spool command changes the pressure force at ``x`` [m], relative to
    mid-stroke [-]: ``g(x)/g(L/2)`` with ``g = A_cap/V_A + A_ann/V_B``.

    A flow ``q`` into a chamber of volume ``V`` raises its pressure at ``R T q / V``,
    so the force rate of one spool command scales with ``A/V`` of both chambers; the
    chambers' volumes are the dead volumes plus the swept ones (``V_A = V_A0 + A_cap
    x``, ``V_B = V_B0 + A_ann (L - x)`` [m^3]).  Near an end stop the small chamber
    makes the force loop many times faster.

    Parameters
    ----------
    x : float
        Measured position [m].
    a_cap, a_ann : float
        Piston areas of chambers A and B [m^2].
    stroke : float
        Stroke [m].
    v_a0, v_b0 : float
        Dead volumes of chambers A and B [m^3].
    """
    xc = min(stroke, max(0.0, x))
    # a chamber without dead volume is taken as 1 mm^3 at its end stop, not as empty
    g = (a_cap / max(1e-9, v_a0 + a_cap * xc)
         + a_ann / max(1e-9, v_b0 + a_ann * (stroke - xc)))
    half = 0.5 * stroke
    g_mid = a_cap / max(1e-9, v_a0 + a_cap * half) + a_ann / max(1e-9, v_b0 + a_ann * half)
    return g / g_mid


@block
def pressure_force(p_a: float, p_b: float, a_cap: float, a_ann: float, p0: float,
                   a_rod: float) -> float:
    """The pressure force on the piston, positive extending [N]:
    ``F = pA A_cap - pB A_ann - p0 A_rod`` (the seed model's Eq. 5; the ambient pressure
    acts on the rod's end).

    Parameters
    ----------
    p_a, p_b : float
        Absolute pressures of chambers A and B [Pa].
    a_cap, a_ann : float
        Piston areas of chambers A and B [m^2].
    p0 : float
        Ambient pressure [Pa].
    a_rod : float
        Rod area [m^2].
    """
    return p_a * a_cap - p_b * a_ann - p0 * a_rod
