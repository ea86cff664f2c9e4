"""Adiabatic compressible pipe flow with friction (Fanno flow), at any pressure ratio.

The gas keeps its stagnation temperature :math:`T_0` along an insulated pipe while
friction drives its Mach number towards 1 (Shapiro, *The Dynamics and
Thermodynamics of Compressible Fluid Flow*, vol. 1, ch. 6.4; White, *Fluid
Mechanics*, 7th ed., Sec. 9.7).  With :math:`a = (k-1)/2`, a section's static
pressure p and mass flux G fix its Mach number,

.. math:: \\left(\\frac{G}{p}\\right)^2 \\frac{R T_0}{k} = M^2 (1 + a M^2),

and the friction length from Mach number M to the sonic point is

.. math:: F(M) = \\frac{1 - M^2}{k M^2} + \\frac{k+1}{2k}
          \\ln\\frac{(k+1) M^2}{2 + (k-1) M^2},

so that a pipe of friction length :math:`f L/d` between the static pressures
:math:`p_1` and :math:`p_2` carries the flux with :math:`F(M_1) - F(M_2) = f L/d`,
or, when the outlet would be supersonic, the choked flux with :math:`M_2 = 1`.
"""

from __future__ import annotations

import math

from pneumo._jit import jitable
from pneumo.physics.pipeflow import friction_slope, isothermal_pipe_flow


@jitable
def fanno_length(M2: float, k: float) -> tuple[float, float]:
    r"""Friction length :math:`f L^*/d` from Mach number M to the sonic point, and its
    derivative with respect to :math:`M^2`.

    :math:`F = (1 - M^2)/(k M^2) + (k+1)/(2k) \ln[(k+1)M^2/(2 + (k-1)M^2)]`
    (Shapiro, Eq. 6.20, in the Darcy friction factor).

    Parameters
    ----------
    M2 : float
        Square of the Mach number [-]
    k : float
        Ratio of specific heats [-]

    Returns
    -------
    tuple of float
        F [-] and dF/d(M^2) [-]

    Examples
    --------
    >>> round(fanno_length(0.25, 1.4)[0], 5)  # Shapiro's Table B.3 at M = 0.5
    1.06906
    """
    F = (1.0 - M2) / (k * M2) + (k + 1.0) / (2.0 * k) * math.log(
        (k + 1.0) * M2 / (2.0 + (k - 1.0) * M2))
    dF = -1.0 / (k * M2 * M2) + (k + 1.0) / (2.0 * k) * (
        1.0 / M2 - (k - 1.0) / (2.0 + (k - 1.0) * M2))
    return F, dF


@jitable
def mach_squared(G: float, p: float, T0: float, k: float, R: float) -> tuple[float, float]:
    r"""Square of the Mach number of a flow of mass flux G at static pressure p, and its
    derivative with respect to :math:`\ln G`.

    Solves :math:`(G/p)^2 R T_0/k = M^2(1 + a M^2)`, :math:`a = (k-1)/2`, for the
    positive root (mass flux :math:`\rho u = p M \sqrt{k/(R T)}` with
    :math:`T = T_0/(1 + a M^2)`).

    Parameters
    ----------
    G : float
        Mass flux [kg/(s m^2)]
    p : float
        Static pressure [Pa]
    T0 : float
        Stagnation temperature [K]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    tuple of float
        M^2 [-] and d(M^2)/d(ln G) [-]

    Examples
    --------
    >>> M2, _ = mach_squared(100.0, 1e5, 293.15, 1.4, 287.05)
    >>> round(M2 ** 0.5, 4)
    0.2437
    """
    a = 0.5 * (k - 1.0)
    Y = (G / p) ** 2 * R * T0 / k
    root = math.sqrt(1.0 + 4.0 * a * Y)
    # (root - 1)/(2 a) without the cancellation at small Y
    return 2.0 * Y / (1.0 + root), 2.0 * Y / root


@jitable
def fanno_pipe_flow(p1: float, p2: float, T0: float, d: float, L: float, roughness: float,
                    mu: float, k: float, R: float) -> float:
    r"""Steady adiabatic mass flow of a gas through a pipe with friction (Fanno), at any
    pressure ratio.

    Solves :math:`F(M_1) - F(\min(M_2, 1)) = f(Re)\,L/d` (:func:`fanno_length`) for
    the mass flux G, with :math:`M_1, M_2` of G at the static pressures
    :math:`p_1, p_2` (:func:`mach_squared`) and :math:`Re = G d/\mu`: a back pressure
    below the sonic outlet's chokes the flow.  Newton's method on :math:`\ln G` with
    the residual's exact slope from the isothermal law's flux
    (:func:`pneumo.physics.pipeflow.isothermal_pipe_flow`, which it meets at low Mach
    numbers), kept inside the bracket where the inlet is subsonic (bisection when a
    step leaves it).  Sources: Shapiro (1953) ch. 6.4; White,
    *Fluid Mechanics*, Sec. 9.7.

    Parameters
    ----------
    p1 : float
        Inlet static pressure [Pa]
    p2 : float
        Outlet static pressure [Pa]
    T0 : float
        Stagnation temperature [K]
    d : float
        Inner diameter [m]
    L : float
        Length [m]
    roughness : float
        Wall roughness [m]
    mu : float
        Dynamic viscosity (at T0) [Pa s]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    float
        Mass flow from side 1 to side 2, 0 when ``p1 <= p2`` [kg/s]

    Examples
    --------
    >>> q = fanno_pipe_flow(7e5, 1e5, 293.15, 0.01, 2.0, 0.0, 1.813e-5, 1.4, 287.05)
    >>> round(q * 1e3, 1)
    88.4
    """
    if p1 <= p2:
        return 0.0
    # the inlet sonic: the largest flux there can be
    hi = math.log(p1 * math.sqrt(k / (R * T0)) * math.sqrt(0.5 * (k + 1.0)))
    lo = hi - 60.0
    # start: the isothermal law's flux, which the adiabatic one meets at low Mach numbers
    area = 0.25 * math.pi * d * d
    u = min(hi - 1e-3, math.log(isothermal_pipe_flow(p1, p2, T0, d, L, roughness, mu, R)
                                / area))
    for _ in range(100):
        G = math.exp(u)
        f, slope = friction_slope(G * d / mu, roughness / d)
        K = f * L / d
        M1, dM1 = mach_squared(G, p1, T0, k, R)
        F1, dF1 = fanno_length(M1, k)
        M2, dM2 = mach_squared(G, p2, T0, k, R)
        F2, dF2 = 0.0, 0.0
        if M2 < 1.0:
            F2, dF2 = fanno_length(M2, k)
            dF2 *= dM2
        r = F1 - F2 - K  # falls as G grows
        if r > 0.0:
            lo = u
        else:
            hi = u
        dr = dF1 * dM1 - dF2 - K * slope
        step = r / dr if dr < 0.0 else 0.0
        new = u - step
        if not (lo < new < hi) or dr >= 0.0:
            new = 0.5 * (lo + hi)
        # Newton converges quadratically: after a step of 1e-8 the error is below 1e-15
        if abs(new - u) < 1e-8 or hi - lo < 1e-13:
            u = new
            break
        u = new
    return math.exp(u) * area
