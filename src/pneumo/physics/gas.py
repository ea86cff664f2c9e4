"""Lumped gas volumes: state relations, energy balance terms and wall heat transfer.

A volume's state is its gas mass ``m`` and internal energy ``U = m cv T``.
With mass and energy as states the mass and energy balances are linear in the
flows, so a closed circuit conserves both to round-off.  The classical
pressure form (PHYSICS.md section 2) follows from ``p = (k - 1) U / V``:

.. math::

    \\dot p = \\frac{k R}{V}\\left(\\sum q_{in} T_{up} - \\sum q_{out} T\\right)
              - k p \\frac{\\dot V}{V} + (k - 1) \\frac{\\dot Q}{V}
"""

from __future__ import annotations

from pneumo._jit import jitable

# the thermal model of a gas volume: no heat, held at its temperature, or a wall
# conductance to a wall temperature
ADIABATIC = 0
ISOTHERMAL = 1
WALL = 2


@jitable
def pressure_from_energy(U: float, V: float, k: float) -> float:
    r"""Pressure of an ideal gas from its internal energy: :math:`p = (k - 1) U / V`.

    Parameters
    ----------
    U : float
        Internal energy of the gas, ``m cv T`` [J]
    V : float
        Volume [m^3]
    k : float
        Ratio of specific heats [-]

    Returns
    -------
    float
        Absolute pressure [Pa]

    Examples
    --------
    >>> round(pressure_from_energy(250.0, 1e-3, 1.4), 6)
    100000.0
    """
    return (k - 1.0) * U / V


@jitable
def temperature_from_energy(U: float, m: float, cv: float) -> float:
    r"""Gas temperature from internal energy and mass: :math:`T = U / (m c_v)`.

    Parameters
    ----------
    U : float
        Internal energy [J]
    m : float
        Gas mass [kg]
    cv : float
        Specific heat at constant volume [J/(kg K)]

    Returns
    -------
    float
        Temperature [K]

    Examples
    --------
    >>> temperature_from_energy(717.625 * 293.15, 1.0, 717.625)
    293.15
    """
    return U / (m * cv)


@jitable
def gas_mass(p: float, V: float, T: float, R: float) -> float:
    r"""Ideal-gas mass in a volume, :math:`m = p V / (R T)` (the seed's Eq. 6 for m0).

    Parameters
    ----------
    p : float
        Absolute pressure [Pa]
    V : float
        Volume [m^3]
    T : float
        Temperature [K]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    float
        Mass [kg]

    Examples
    --------
    >>> round(gas_mass(1e5, 1e-3, 293.15, 287.05), 7)
    0.0011884
    """
    return p * V / (R * T)


@jitable
def wall_heat_flow(hA: float, T_wall: float, T: float) -> float:
    r"""Heat flow from the wall into the gas, :math:`\dot Q = hA (T_w - T)`.

    Parameters
    ----------
    hA : float
        Heat transfer conductance, coefficient times wall area [W/K]
    T_wall : float
        Wall temperature [K]
    T : float
        Gas temperature [K]

    Returns
    -------
    float
        Heat flow into the gas [W]

    Examples
    --------
    >>> wall_heat_flow(2.0, 293.15, 303.15)
    -20.0
    """
    return hA * (T_wall - T)


@jitable
def internal_energy_rate(h_net: float, p: float, dVdt: float, q_dot: float) -> float:
    r"""First law for an open volume.

    .. math::

        \dot U = \sum \dot H_{in} - \sum \dot H_{out} - p \dot V + \dot Q

    Parameters
    ----------
    h_net : float
        Net enthalpy flow into the volume, ``sum(cp T_up q)`` [W]
    p : float
        Absolute pressure [Pa]
    dVdt : float
        Rate of change of the volume [m^3/s]
    q_dot : float
        Heat flow into the gas [W]

    Returns
    -------
    float
        Rate of change of the internal energy [W]

    Examples
    --------
    >>> internal_energy_rate(100.0, 2e5, 1e-4, -5.0)
    75.0
    """
    return h_net - p * dVdt + q_dot


@jitable
def pressure_from_energy_partials(U: float, V: float, k: float) -> tuple[float, float]:
    r"""Partial derivatives of :func:`pressure_from_energy`.

    :math:`\partial p/\partial U = (k - 1)/V`, :math:`\partial p/\partial V = -p/V`.

    Parameters
    ----------
    U : float
        Internal energy of the gas [J]
    V : float
        Volume [m^3]
    k : float
        Ratio of specific heats [-]

    Returns
    -------
    tuple of float
        dp/dU [Pa/J] and dp/dV [Pa/m^3]

    Examples
    --------
    >>> [round(d) for d in pressure_from_energy_partials(250.0, 1e-3, 1.4)]
    [400, -100000000]
    """
    dp_dU = (k - 1.0) / V
    return dp_dU, -dp_dU * U / V


@jitable
def temperature_from_energy_partials(U: float, m: float, cv: float) -> tuple[float, float]:
    r"""Partial derivatives of :func:`temperature_from_energy`.

    :math:`\partial T/\partial U = 1/(m c_v)`, :math:`\partial T/\partial m = -T/m`.

    Parameters
    ----------
    U : float
        Internal energy [J]
    m : float
        Gas mass [kg]
    cv : float
        Specific heat at constant volume [J/(kg K)]

    Returns
    -------
    tuple of float
        dT/dU [K/J] and dT/dm [K/kg]

    Examples
    --------
    >>> temperature_from_energy_partials(717.625 * 293.15, 1.0, 717.625)[1]
    -293.15
    """
    dT_dU = 1.0 / (m * cv)
    return dT_dU, -U * dT_dU / m


@jitable
def wall_heat_flow_slope(hA: float) -> float:
    r"""Derivative of :func:`wall_heat_flow` by the gas temperature, :math:`-hA` [W/K].

    Parameters
    ----------
    hA : float
        Heat transfer conductance [W/K]

    Returns
    -------
    float
        d(Q_dot)/dT [W/K]

    Examples
    --------
    >>> wall_heat_flow_slope(2.0)
    -2.0
    """
    return -hA
