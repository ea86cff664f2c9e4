"""The viscosity of air, and the flow through the seed's linearised resistance.

A pipe's volume goes to the nodes of its segments (see :mod:`pneumo.components.lines`),
the friction of each segment to a path between them whose flow law is in
:mod:`pneumo.physics.pipeflow`.
"""

from __future__ import annotations

import math

from pneumo._jit import jitable

#: Sutherland's law for air: reference viscosity [Pa s] at the reference temperature [K],
#: and Sutherland's constant [K] (White, Viscous Fluid Flow, 3rd ed., Table 1-2)
MU_REF = 1.716e-5
T_MU_REF = 273.15
SUTHERLAND_S = 110.4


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
    ratio = T / T_MU_REF
    # ratio^1.5 as ratio sqrt(ratio): a square root costs a fraction of a power
    return MU_REF * ratio * math.sqrt(ratio) * (T_MU_REF + SUTHERLAND_S) / (T + SUTHERLAND_S)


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


@jitable
def air_viscosity_log_slope(T: float) -> float:
    r"""Logarithmic slope of :func:`air_viscosity`,
    :math:`d\ln\mu/dT = 3/(2T) - 1/(T + S)` [1/K].

    Parameters
    ----------
    T : float
        Gas temperature [K]

    Returns
    -------
    float
        d ln(mu) / dT [1/K]

    Examples
    --------
    >>> round(air_viscosity_log_slope(293.15) * 1e3, 4)
    2.6388
    """
    return 1.5 / T - 1.0 / (T + SUTHERLAND_S)


@jitable
def linear_mass_flow_partials(p1: float, p2: float, G: float, dpc: float
                              ) -> tuple[float, float, float]:
    r""":func:`linear_mass_flow` and its partial derivatives: :math:`\pm G` once cracked.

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
    tuple of float
        q [kg/s], dq/dp1 [kg/(s Pa)], dq/dp2 [kg/(s Pa)]

    Examples
    --------
    >>> linear_mass_flow_partials(6e5, 5e5, 1e-7, 2e4)[1:]
    (1e-07, -1e-07)
    """
    # at the cracking limit itself: the slope of the open side
    if p1 - p2 - dpc < 0.0:
        return 0.0, 0.0, 0.0
    return G * (p1 - p2 - dpc), G, -G
