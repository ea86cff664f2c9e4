"""Flow through pipes and through the seed's linearised resistance.

A pipe is lumped: its volume goes to the nodes at its ends (see
:mod:`pneumo.components.lines`), its friction to one restriction between them,
whose flow is computed here.
"""

from __future__ import annotations

import math

from pneumo._jit import jitable

#: Sutherland's law for air: reference viscosity [Pa s] at the reference temperature [K],
#: and Sutherland's constant [K] (White, Viscous Fluid Flow, 3rd ed., Table 1-2)
MU_REF = 1.716e-5
T_MU_REF = 273.15
SUTHERLAND_S = 110.4

#: Blasius' friction factor of a smooth tube, f = 0.3164 Re^-0.25 (4000 < Re < 1e5)
BLASIUS = 0.3164


@jitable
def air_viscosity(T: float) -> float:
    r"""Dynamic viscosity of air by Sutherland's law.

    :math:`\mu = \mu_{ref} (T/T_{ref})^{3/2} (T_{ref} + S)/(T + S)`
    (White, Viscous Fluid Flow, Eq. 1-36).

    Parameters
    ----------
    T : float
        Gas temperature [K]

    Returns
    -------
    float
        Dynamic viscosity [Pa s]

    Examples
    --------
    >>> round(air_viscosity(293.15) * 1e6, 2)
    18.13
    """
    return MU_REF * (T / T_MU_REF) ** 1.5 * (T_MU_REF + SUTHERLAND_S) / (T + SUTHERLAND_S)


@jitable
def choked_mass_flux(p1: float, T1: float, k: float, R: float) -> float:
    r"""Largest mass flux of a gas through a throat, at sonic speed.

    :math:`p_1\sqrt{k/(R T_1)}\,(2/(k+1))^{(k+1)/(2(k-1))}` (isentropic nozzle).

    Parameters
    ----------
    p1 : float
        Upstream stagnation pressure [Pa]
    T1 : float
        Upstream stagnation temperature [K]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    float
        Mass flux [kg/(s m^2)]

    Examples
    --------
    >>> round(choked_mass_flux(1e6, 293.15, 1.4, 287.05), 1)
    2360.5
    """
    return p1 * math.sqrt(k / (R * T1)) * (2.0 / (k + 1.0)) ** ((k + 1.0) / (2.0 * (k - 1.0)))


@jitable
def pipe_mass_flow(p1: float, T1: float, p2: float, d: float, L: float, k: float,
                   R: float) -> float:
    r"""Mass flow through a straight smooth pipe from side 1 to side 2 (``p1 >= p2``).

    The smallest of three limits, each a textbook result for a pipe of inner
    diameter d and length L with the gas at the upstream temperature:

    * laminar, isothermal compressible Hagen-Poiseuille:
      :math:`q = \pi d^4 (p_1^2 - p_2^2) / (256\,\mu L R T)`;
    * turbulent, Darcy-Weisbach with Blasius' friction factor
      :math:`f = 0.3164\,Re^{-1/4}` and the mean density
      :math:`\bar\rho = (p_1+p_2)/(2RT)`:
      :math:`\Delta p = f (L/d)\,q^2 / (2\bar\rho A^2)`, solved for q;
    * choking of the bore: :math:`q \le A\,p_1\sqrt{k/(RT)}\,(2/(k+1))^{(k+1)/(2(k-1))}`.

    The laminar and turbulent laws meet at Re = (64/0.3164)^(4/3) = 1187; taking the smaller flow
    makes the law continuous there (sources: White, Fluid Mechanics, Eqs. 6.40
    and 6.48; Shapiro, Compressible Fluid Flow, ch. 6).

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure [Pa]
    d : float
        Inner diameter [m]
    L : float
        Length [m]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    float
        Mass flow from side 1 to side 2 [kg/s]

    Examples
    --------
    >>> q = pipe_mass_flow(7e5, 293.15, 6.9e5, 0.01, 2.0, 1.4, 287.05)
    >>> round(q * 1e3, 2)
    17.34
    """
    if p1 <= p2:
        return 0.0
    A = 0.25 * math.pi * d * d
    mu = air_viscosity(T1)
    q_laminar = math.pi * d**4 * (p1 * p1 - p2 * p2) / (256.0 * mu * L * R * T1)
    rho_mean = (p1 + p2) / (2.0 * R * T1)
    # dp = BLASIUS (4 q / (pi d mu))^-1/4 (L/d) q^2 / (2 rho A^2), solved for q
    q_turbulent = (
        (p1 - p2) * 2.0 * rho_mean * A * A * d / (BLASIUS * L)
        * (4.0 / (math.pi * d * mu)) ** 0.25
    ) ** (1.0 / 1.75)
    q_choked = A * choked_mass_flux(p1, T1, k, R)
    return min(q_laminar, q_turbulent, q_choked)


@jitable
def linear_mass_flow(p1: float, p2: float, G: float, dpc: float) -> float:
    r"""Mass flow through the seed's linearised resistance, side 1 to side 2 (``p1 >= p2``).

    :math:`q = G\,\max(0, p_1 - p_2 - \Delta p_c)`: the seed's T-joint (Figs. 12
    and 13) relates flow to pressure difference by a constant gain; a check
    valve in the branch adds its cracking pressure :math:`\Delta p_c`.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    p2 : float
        Downstream absolute pressure [Pa]
    G : float
        Flow gain [kg/(s Pa)]
    dpc : float
        Cracking pressure [Pa]

    Returns
    -------
    float
        Mass flow from side 1 to side 2 [kg/s]

    Examples
    --------
    >>> linear_mass_flow(6e5, 5e5, 1e-7, 2e4)
    0.008
    """
    return G * max(0.0, p1 - p2 - dpc)
