"""Cylinder geometry, its force balance, and dry plus viscous friction."""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from pneumo._jit import jitable


@jitable
def piston_areas(bore: float, rod: float) -> tuple[float, float, float]:
    r"""Cap-side area, rod-side annulus and rod cross-section of a cylinder.

    .. math::

        A_D = \frac{\pi D^2}{4}, \quad A_d = \frac{\pi (D^2 - d^2)}{4}, \quad
        A_{rod} = \frac{\pi d^2}{4}

    The annulus is ``D^2 - d^2``; the seed paper's Eq. 2 misprints it as ``(D - d)^2``.

    Parameters
    ----------
    bore : float
        Piston diameter D [m]
    rod : float
        Rod diameter d [m]

    Returns
    -------
    tuple of float
        ``(A_D, A_d, A_rod)`` [m^2]

    Examples
    --------
    >>> [round(a * 1e6, 2) for a in piston_areas(0.08, 0.036)]
    [5026.55, 4008.67, 1017.88]
    """
    a_cap = math.pi * bore * bore / 4.0
    a_rod = math.pi * rod * rod / 4.0
    return a_cap, a_cap - a_rod, a_rod


@jitable
def driving_force(
    pA: float, pB: float, p0: float, A_cap: float, A_ann: float, A_rod: float, F_ext: float
) -> float:
    r"""Net force on the piston except friction (seed Eq. 5 with the load force).

    .. math::

        F = p_A A_D - p_B A_d - p_0 A_{rod} - F_{ext}

    The atmosphere acts on the rod's end, so a cylinder vented on both sides
    (``pA = pB = p0``) feels no force.

    Parameters
    ----------
    pA : float
        Cap-side chamber absolute pressure [Pa]
    pB : float
        Rod-side chamber absolute pressure [Pa]
    p0 : float
        Ambient absolute pressure acting on the rod end [Pa]
    A_cap : float
        Cap-side piston area [m^2]
    A_ann : float
        Rod-side annulus area [m^2]
    A_rod : float
        Rod cross-section [m^2]
    F_ext : float
        External load force, positive against extension [N]

    Returns
    -------
    float
        Force in the extending direction, friction excluded [N]

    Examples
    --------
    >>> a = piston_areas(0.08, 0.036)
    >>> abs(driving_force(1e5, 1e5, 1e5, a[0], a[1], a[2], 0.0)) < 1e-9
    True
    """
    return pA * A_cap - pB * A_ann - p0 * A_rod - F_ext


@jitable
def breakaway_direction(F_drive: float, F_static: float, at_lower: bool, at_upper: bool) -> int:
    """Direction in which a piston at rest starts to slide, or 0 if it sticks.

    A piston at rest stays at rest while the magnitude of the driving force is
    at most the static (break-away) friction.  At an end stop only a force
    pulling it away from the stop counts.

    Parameters
    ----------
    F_drive : float
        Net force except friction, positive extending [N]
    F_static : float
        Static (break-away) friction force [N]
    at_lower : bool
        Piston rests on the retracted end stop [-]
    at_upper : bool
        Piston rests on the extended end stop [-]

    Returns
    -------
    int
        +1 (extends), -1 (retracts) or 0 (sticks) [-]

    Examples
    --------
    >>> breakaway_direction(100.0, 40.0, False, True)
    0
    >>> breakaway_direction(-100.0, 40.0, False, False)
    -1
    """
    if F_drive > F_static and not at_upper:
        return 1
    if F_drive < -F_static and not at_lower:
        return -1
    return 0


@jitable
def stribeck_friction(v: float, direction: float, F_coulomb: float, F_static: float,
                      v_stribeck: float, c_viscous: float) -> float:
    r"""Friction while sliding, with the Stribeck effect.

    :math:`F = s\,[F_c + (F_s - F_c)\,e^{-(v/v_s)^2}] + c\,v`, s the sliding
    direction (Armstrong-Helouvry, Dupont and Canudas de Wit 1994, Eq. 8).  With
    ``v_stribeck`` 0 it is Coulomb + viscous friction.

    Parameters
    ----------
    v : float
        Piston velocity [m/s]
    direction : float
        Sliding direction, +1 extending or -1 retracting [-]
    F_coulomb : float
        Coulomb (kinetic) friction force [N]
    F_static : float
        Static (break-away) friction force [N]
    v_stribeck : float
        Stribeck velocity, 0 for none [m/s]
    c_viscous : float
        Viscous friction coefficient [N s/m]

    Returns
    -------
    float
        Friction force opposing the motion, positive against extension [N]

    Examples
    --------
    >>> stribeck_friction(0.0, 1.0, 60.0, 90.0, 0.01, 50.0)
    90.0
    >>> round(stribeck_friction(0.05, 1.0, 60.0, 90.0, 0.01, 50.0), 6)
    62.5
    """
    if v_stribeck <= 0.0:
        return direction * F_coulomb + c_viscous * v
    r = v / v_stribeck
    return direction * (F_coulomb + (F_static - F_coulomb) * math.exp(-r * r)) + c_viscous * v


#: a position, or an array of positions
X = TypeVar("X", float, np.ndarray)


@jitable
def spring_force(x: X, k_return: float, F_preload: float, k_load: float, s_load: float) -> X:
    r"""Spring forces on the rod, positive against extension.

    A return spring :math:`F_0 + k_r x` (single-acting cylinder) and the seed's
    load spring :math:`C_s (x - s_{Cs})` that engages once the stroke exceeds
    :math:`s_{Cs}` (seed, Fig. 7).

    Parameters
    ----------
    x : float or ndarray
        Piston position from the retracted end [m]
    k_return : float
        Return spring rate [N/m]
    F_preload : float
        Return spring force at x = 0 [N]
    k_load : float
        Load spring stiffness Cs [N/m]
    s_load : float
        Position where the load spring engages s_Cs [m]

    Returns
    -------
    float
        Spring force [N]

    Examples
    --------
    >>> round(float(spring_force(0.3, 0.0, 0.0, 1000.0, 0.25)), 9)
    50.0
    """
    # max(x - s_Cs, 0) instead of a branch: the same number (the load spring adds exactly
    # zero before it engages), and the function takes arrays of positions as well
    return F_preload + k_return * x + k_load * np.maximum(x - s_load, 0.0)


@jitable
def poppet_force(p_out: float, p0: float, A_diaphragm: float, F_set: float, k: float,
                 y: float, w: float, y_max: float, k_stop: float, c_stop: float) -> float:
    r"""Net opening force on a pressure reducing valve's closing element, damping excluded.

    :math:`F = F_{set} - (p_{out} - p_0) A_m - k y + F_{stop}`: the set spring
    pushes the poppet open, the outlet pressure on the diaphragm pushes it
    closed, the poppet's own spring adds rate k (a direct-acting regulator with
    a balanced poppet; Beater, Pneumatic Drives, sec. 6.3).  The seat (y = 0) and
    the lift limit (y = y_max) are stiff contacts,
    :math:`F_{stop} = \max(0, k_s \delta + c_s \dot\delta \min(1, \delta/\delta_0))` for a
    penetration :math:`\delta > 0` (the damping fades in over :math:`\delta_0 = 1` µm so
    that the force stays continuous at contact; a contact only pushes).

    Parameters
    ----------
    p_out : float
        Outlet (working chamber) absolute pressure [Pa]
    p0 : float
        Ambient absolute pressure on the other side of the diaphragm [Pa]
    A_diaphragm : float
        Diaphragm effective area [m^2]
    F_set : float
        Set spring force at zero lift [N]
    k : float
        Total spring rate on the poppet [N/m]
    y : float
        Lift [m]
    w : float
        Lift velocity [m/s]
    y_max : float
        Lift limit [m]
    k_stop : float
        Contact stiffness of the seat and the lift limit [N/m]
    c_stop : float
        Contact damping [N s/m]

    Returns
    -------
    float
        Force in the opening direction [N]

    Examples
    --------
    >>> poppet_force(7e5, 1e5, 1e-3, 600.0, 1e4, 0.0, 0.0, 2e-3, 1e7, 1e3)
    0.0
    """
    F = F_set - (p_out - p0) * A_diaphragm - k * y
    delta0 = 1e-6
    # a contact pushes and never pulls: its damping cannot hold the poppet on a stop
    if y < 0.0:
        depth = -y
        F += max(0.0, k_stop * depth - c_stop * w * min(1.0, depth / delta0))
    elif y > y_max:
        depth = y - y_max
        F -= max(0.0, k_stop * depth + c_stop * w * min(1.0, depth / delta0))
    return F


@jitable
def stribeck_friction_slope(v: float, direction: float, F_coulomb: float, F_static: float,
                            v_stribeck: float, c_viscous: float) -> float:
    r"""Derivative of :func:`stribeck_friction` by the velocity.

    :math:`dF/dv = -2 s (F_s - F_c)\,(v/v_s^2)\,e^{-(v/v_s)^2} + c` (c alone without a
    Stribeck velocity).

    Parameters
    ----------
    v : float
        Piston velocity [m/s]
    direction : float
        Sliding direction, +1 or -1 [-]
    F_coulomb : float
        Coulomb friction force [N]
    F_static : float
        Static friction force [N]
    v_stribeck : float
        Stribeck velocity, 0 for none [m/s]
    c_viscous : float
        Viscous friction coefficient [N s/m]

    Returns
    -------
    float
        dF/dv [N s/m]

    Examples
    --------
    >>> stribeck_friction_slope(0.0, 1.0, 60.0, 90.0, 0.01, 50.0)
    50.0
    """
    if v_stribeck <= 0.0:
        return c_viscous
    r = v / v_stribeck
    return (-2.0 * direction * (F_static - F_coulomb) * r / v_stribeck * math.exp(-r * r)
            + c_viscous)


@jitable
def spring_force_slope(x: float, k_return: float, k_load: float, s_load: float) -> float:
    r"""Derivative of :func:`spring_force` by the position: :math:`k_r`, plus :math:`C_s`
    once the load spring is engaged (:math:`x > s_{Cs}`).

    Parameters
    ----------
    x : float
        Piston position [m]
    k_return : float
        Return spring rate [N/m]
    k_load : float
        Load spring stiffness Cs [N/m]
    s_load : float
        Position where the load spring engages [m]

    Returns
    -------
    float
        dF/dx [N/m]

    Examples
    --------
    >>> spring_force_slope(0.3, 0.0, 1000.0, 0.25)
    1000.0
    """
    return k_return + (k_load if x > s_load else 0.0)


@jitable
def poppet_force_partials(y: float, w: float, y_max: float, k: float, A_diaphragm: float,
                          k_stop: float, c_stop: float) -> tuple[float, float, float]:
    r"""Partial derivatives of :func:`poppet_force` (it is linear in the set force, slope 1).

    :math:`\partial F/\partial p_{out} = -A_m`; by the lift :math:`-k` plus, in contact,
    :math:`-(k_s + c_s \dot\delta/\delta_0)` (while the damping fades in) or
    :math:`-k_s`; by the velocity :math:`-c_s \min(1, \delta/\delta_0)` in contact.  A
    contact whose force is clipped at zero adds nothing.

    Parameters
    ----------
    y : float
        Lift [m]
    w : float
        Lift velocity [m/s]
    y_max : float
        Lift limit [m]
    k : float
        Total spring rate on the poppet [N/m]
    A_diaphragm : float
        Diaphragm effective area [m^2]
    k_stop : float
        Contact stiffness [N/m]
    c_stop : float
        Contact damping [N s/m]

    Returns
    -------
    tuple of float
        dF/dp_out [m^2], dF/dy [N/m], dF/dw [N s/m]

    Examples
    --------
    >>> poppet_force_partials(1e-3, 0.0, 2e-3, 1e4, 1e-3, 1e7, 1e3)
    (-0.001, -10000.0, 0.0)
    """
    delta0 = 1e-6
    dF_dy = -k
    dF_dw = 0.0
    if y < 0.0:
        depth = -y
        fade = min(1.0, depth / delta0)
        if k_stop * depth - c_stop * w * fade > 0.0:
            dfade = 1.0 / delta0 if depth < delta0 else 0.0
            dF_dy -= k_stop - c_stop * w * dfade
            dF_dw -= c_stop * fade
    elif y > y_max:
        depth = y - y_max
        fade = min(1.0, depth / delta0)
        if k_stop * depth + c_stop * w * fade > 0.0:
            dfade = 1.0 / delta0 if depth < delta0 else 0.0
            dF_dy -= k_stop + c_stop * w * dfade
            dF_dw -= c_stop * fade
    return -A_diaphragm, dF_dy, dF_dw
