"""Cylinder geometry, its force balance, and dry plus viscous friction."""

from __future__ import annotations

import math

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
def sliding_friction(v: float, direction: float, F_coulomb: float, c_viscous: float) -> float:
    r"""Friction force while sliding: :math:`F = F_c\,\mathrm{sign}(v) + c\,v`.

    The sign comes from the sliding direction of the hybrid mode, not from the
    velocity, so that friction stays consistent at the instant sliding starts.

    Parameters
    ----------
    v : float
        Piston velocity [m/s]
    direction : float
        Sliding direction, +1 extending or -1 retracting [-]
    F_coulomb : float
        Coulomb (kinetic) friction force [N]
    c_viscous : float
        Viscous friction coefficient [N s/m]

    Returns
    -------
    float
        Friction force opposing the motion, positive against extension [N]

    Examples
    --------
    >>> sliding_friction(0.5, 1.0, 60.0, 50.0)
    85.0
    """
    return direction * F_coulomb + c_viscous * v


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
