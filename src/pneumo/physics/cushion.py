"""End-of-stroke cushioning: the spear closing the cushion bore, the elastic bumper, and the
closed form of a trapped volume stopping a mass (docs/physics.md, sections 5.1 and 5.2)."""

from __future__ import annotations

import math

from pneumo._jit import jitable


@jitable
def spear_opening(x: float, x_open: float, x_shut: float) -> float:
    r"""Opening of a cushion bore as the spear enters it [-].

    The bore is fully open until the piston reaches the cushion entry ``x_open`` and
    shut beyond ``x_shut`` (the spear's seal engaged), linear in between (the spear's
    taper):

    .. math::

        o(x) = \min\left(1, \max\left(0, \frac{x - x_{shut}}{x_{open} - x_{shut}}\right)
        \right)

    The same form serves both ends: at the extended end ``x_open < x_shut``, at the
    retracted end ``x_open > x_shut``.

    Parameters
    ----------
    x : float
        Piston position [m]
    x_open : float
        Position of the cushion entry, where the bore is still fully open [m]
    x_shut : float
        Position beyond which the bore is shut [m]

    Returns
    -------
    float
        Opening, 0 shut to 1 open [-]

    Examples
    --------
    >>> spear_opening(0.385, 0.38, 0.39), spear_opening(0.2, 0.38, 0.39)
    (0.5, 1.0)
    """
    fraction = (x - x_shut) / (x_open - x_shut)
    return min(1.0, max(0.0, fraction))


@jitable
def bumper_force(x: float, v: float, stroke: float, s_ret: float, k_ret: float, c_ret: float,
                 s_ext: float, k_ext: float, c_ext: float) -> float:
    r"""Force of the elastic bumpers on the piston, in the extending direction [N].

    A bumper of thickness :math:`s` in front of each rigid stop touches the piston
    once it is within :math:`s` of the stop; compressed by :math:`\delta` it pushes
    back with a spring-damper force that never pulls (the contact of Simscape's
    "Translational Hard Stop" with a stiffness and a damping; clipped at zero, as
    Hunt and Crossley 1975 point out the damper alone would pull at separation):

    .. math::

        F = \max(0, k \delta + c \dot\delta), \quad
        \delta_{ext} = x - (L - s_{ext}), \quad \delta_{ret} = s_{ret} - x

    Parameters
    ----------
    x : float
        Piston position [m]
    v : float
        Piston velocity [m/s]
    stroke : float
        Stroke L, the position of the rigid stop at the extended end [m]
    s_ret : float
        Bumper thickness at the retracted end, 0 for none [m]
    k_ret : float
        Bumper stiffness at the retracted end [N/m]
    c_ret : float
        Bumper damping at the retracted end [N s/m]
    s_ext : float
        Bumper thickness at the extended end, 0 for none [m]
    k_ext : float
        Bumper stiffness at the extended end [N/m]
    c_ext : float
        Bumper damping at the extended end [N s/m]

    Returns
    -------
    float
        Bumper force in the extending direction [N]

    Examples
    --------
    >>> round(bumper_force(0.399, 0.0, 0.4, 0.0, 0.0, 0.0, 0.002, 1e6, 0.0), 6)
    -1000.0
    """
    F = 0.0
    if s_ext > 0.0:
        d = x - (stroke - s_ext)
        if d > 0.0:
            F -= max(0.0, k_ext * d + c_ext * v)
    if s_ret > 0.0:
        d = s_ret - x
        if d > 0.0:
            F += max(0.0, k_ret * d - c_ret * v)
    return F


def adiabatic_stop(mass: float, v0: float, p1: float, V1: float, area: float, p_back: float,
                   k: float = 1.4) -> tuple[float, float]:
    r"""Stopping distance and peak pressure of a sealed cushion stopping a mass.

    A mass :math:`M` enters the cushion at :math:`v_0`; the trapped gas (volume
    :math:`V_1` at :math:`p_1`, acting on the piston area :math:`A`) is compressed
    adiabatically and reversibly, :math:`p V^k = p_1 V_1^k`, against a constant
    pressure :math:`p_b` on the same area behind the piston.  The mass stops where
    the gas has taken its kinetic energy:

    .. math::

        \frac{1}{2} M v_0^2 = \frac{p_2 V_2 - p_1 V_1}{k - 1} - p_b (V_1 - V_2), \quad
        p_2 = p_1 (V_1 / V_2)^k, \quad V_2 = V_1 - A s

    solved for :math:`V_2` by bisection (the right side grows monotonically as
    :math:`V_2` falls).  The work integral is the boundary work of a polytropic
    process of an ideal gas with exponent k (Cengel and Boles, Thermodynamics).

    Parameters
    ----------
    mass : float
        Moving mass [kg]
    v0 : float
        Speed at the cushion entry [m/s]
    p1 : float
        Absolute pressure of the trapped gas at the entry [Pa]
    V1 : float
        Trapped volume at the entry [m^3]
    area : float
        Piston area on which the trapped gas acts [m^2]
    p_back : float
        Constant absolute pressure acting on the same area from behind [Pa]
    k : float
        Ratio of specific heats [-]

    Returns
    -------
    tuple of float
        ``(s, p2)``: the stopping distance [m] and the peak pressure [Pa abs]

    Examples
    --------
    >>> s, p2 = adiabatic_stop(5.0, 1.0, 1e5, 1e-4, 4e-3, 1e5)
    >>> round(s * 1e3, 3), round(p2 / 1e5, 3)
    (11.701, 2.42)
    """
    E = 0.5 * mass * v0 * v0

    def absorbed(V2: float) -> float:
        p2 = p1 * (V1 / V2) ** k
        return (p2 * V2 - p1 * V1) / (k - 1.0) - p_back * (V1 - V2)

    lo, hi = V1 * 1e-12, V1
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if absorbed(mid) > E:
            lo = mid
        else:
            hi = mid
    V2 = math.sqrt(lo * hi)
    return (V1 - V2) / area, p1 * (V1 / V2) ** k


@jitable
def spear_opening_slope(x: float, x_open: float, x_shut: float) -> float:
    r"""Derivative of :func:`spear_opening` by the position: :math:`1/(x_{open} -
    x_{shut})` on the taper, 0 where the bore is fully open or shut [1/m].

    Parameters
    ----------
    x : float
        Piston position [m]
    x_open : float
        Position of the cushion entry [m]
    x_shut : float
        Position beyond which the bore is shut [m]

    Returns
    -------
    float
        do/dx [1/m]

    Examples
    --------
    >>> round(spear_opening_slope(0.385, 0.38, 0.39), 6)
    -100.0
    """
    fraction = (x - x_shut) / (x_open - x_shut)
    if fraction <= 0.0 or fraction >= 1.0:
        return 0.0
    return 1.0 / (x_open - x_shut)


@jitable
def bumper_force_partials(x: float, v: float, stroke: float, s_ret: float, k_ret: float,
                          c_ret: float, s_ext: float, k_ext: float, c_ext: float
                          ) -> tuple[float, float]:
    r"""Partial derivatives of :func:`bumper_force` by position and velocity.

    A compressed bumper that pushes contributes :math:`\mp k` and :math:`\mp c`
    (:math:`-` at the extended end, where :math:`\delta = x - (L - s)`, the force
    :math:`-(k\delta + c v)`; at the retracted end :math:`\delta = s - x`, the force
    :math:`k\delta - c v`); a bumper not touching, or whose force is clipped at zero,
    nothing.

    Parameters
    ----------
    x : float
        Piston position [m]
    v : float
        Piston velocity [m/s]
    stroke : float
        Stroke [m]
    s_ret : float
        Bumper thickness at the retracted end [m]
    k_ret : float
        Bumper stiffness at the retracted end [N/m]
    c_ret : float
        Bumper damping at the retracted end [N s/m]
    s_ext : float
        Bumper thickness at the extended end [m]
    k_ext : float
        Bumper stiffness at the extended end [N/m]
    c_ext : float
        Bumper damping at the extended end [N s/m]

    Returns
    -------
    tuple of float
        dF/dx [N/m] and dF/dv [N s/m]

    Examples
    --------
    >>> bumper_force_partials(0.399, 0.0, 0.4, 0.0, 0.0, 0.0, 0.002, 1e6, 0.0)
    (-1000000.0, 0.0)
    """
    dF_dx = 0.0
    dF_dv = 0.0
    if s_ext > 0.0:
        d = x - (stroke - s_ext)
        if d > 0.0 and k_ext * d + c_ext * v > 0.0:
            dF_dx -= k_ext
            dF_dv -= c_ext
    if s_ret > 0.0:
        d = s_ret - x
        if d > 0.0 and k_ret * d - c_ret * v > 0.0:
            dF_dx -= k_ret
            dF_dv -= c_ret
    return dF_dx, dF_dv
