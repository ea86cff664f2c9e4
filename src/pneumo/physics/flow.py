"""Mass flow through pneumatic restrictions (valve paths, orifices, fittings).

Every law here is a plain function of SI floats, written in the subset of
Python that numba compiles.  The one-way functions take the upstream state
(``p1``, ``T1``) and the downstream pressure ``p2 <= p1``; :func:`restriction_flow`
gives the signed flow between two sides in either direction, the gas carrying
the temperature of the side it leaves.

Near equal pressures each law is replaced by a straight line in ``1 - r``
(the laminar region of MathWorks' "Orifice ISO 6358 (G)"), which removes the
infinite slope at ``r = 1`` that would stiffen the equations.
"""

from __future__ import annotations

import math

from pneumo._jit import jitable
from pneumo.physics.constants import B_LAMINAR, GAMMA_AIR, R_AIR, RHO_ANR, T_ANR

#: Flow law codes used in the flat circuit description.
LAW_ISO6358 = 0
LAW_NOZZLE = 1
LAW_SEED = 2
#: codes of the laws in :mod:`pneumo.physics.lines`, dispatched by the kernel
LAW_PIPE = 3
LAW_LINEAR = 4


@jitable
def _power(x: float, m: float) -> float:
    """``x ** m``, with the square root of the 1989 law (m = 0.5) taken directly: it is faster."""
    return math.sqrt(x) if m == 0.5 else x**m


@jitable
def iso6358_mass_flow(
    p1: float,
    T1: float,
    p2: float,
    C: float,
    b: float,
    m: float = 0.5,
    dpc: float = 0.0,
    rho0: float = RHO_ANR,
    T0: float = T_ANR,
    b_lam: float = B_LAMINAR,
) -> float:
    r"""Mass flow through a restriction after ISO 6358-1:2013 (1989 form for m = 0.5, dpc = 0).

    .. math::

        q_m = C \rho_0 p_1 \sqrt{T_0/T_1}
        \left[1 - \left(\frac{r - b}{1 - \Delta p_c/p_1 - b}\right)^2\right]^m,
        \quad r = p_2/p_1

    choked (:math:`q_m = C \rho_0 p_1 \sqrt{T_0/T_1}`) for :math:`r \le b`, zero for
    :math:`r \ge 1 - \Delta p_c/p_1`.  Between the laminar ratio and that limit the
    law is the straight line in :math:`r` that meets it at the laminar ratio and is
    zero at the limit.  The laminar ratio is placed at the same fraction of the
    subsonic range as ``b_lam`` is for the 1989 law: ``b + (b_lam - b)/(1 - b)
    (1 - dpc/p1 - b)``.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    C : float
        Sonic conductance [m^3/(s Pa)]
    b : float
        Critical pressure ratio, 0 <= b < 1 [-]
    m : float
        Subsonic index (0.5 in the 1989 standard) [-]
    dpc : float
        Cracking pressure: no flow while ``p1 - p2 <= dpc`` [Pa]
    rho0 : float
        Density of the ISO 8778 reference atmosphere [kg/m^3]
    T0 : float
        Temperature of the ISO 8778 reference atmosphere [K]
    b_lam : float
        Pressure ratio where the laminar region starts (1989 form) [-]

    Returns
    -------
    float
        Mass flow from the upstream to the downstream side [kg/s]

    References
    ----------
    ISO 6358:1989 and ISO 6358-1:2013, Pneumatic fluid power - Determination of
    flow-rate characteristics of components; MathWorks, "Orifice ISO 6358 (G)".

    Examples
    --------
    SMC SY3000 (C = 1.1 dm^3/(s bar), b = 0.28) from 7 to 6 bar abs, in l/min ANR:

    >>> q = iso6358_mass_flow(7e5, 293.15, 6e5, 1.1e-8, 0.28)
    >>> round(q / 1.185 * 60e3, 1)
    276.2
    """
    if p1 <= 0.0 or p2 >= p1:
        return 0.0
    r_max = 1.0 - dpc / p1
    r = p2 / p1
    if r >= r_max:
        return 0.0
    q_choked = C * rho0 * p1 * math.sqrt(T0 / T1)
    if r <= b:
        # also when the cracking pressure leaves no subsonic range (r_max <= b)
        return q_choked
    span = r_max - b
    r_lam = b + (b_lam - b) / (1.0 - b) * span
    if r <= r_lam:
        s = (r - b) / span
        return q_choked * _power(1.0 - s * s, m)
    s_lam = (r_lam - b) / span
    q_lam = q_choked * _power(1.0 - s_lam * s_lam, m)
    return q_lam * (r_max - r) / (r_max - r_lam)


@jitable
def nozzle_mass_flow(
    p1: float,
    T1: float,
    p2: float,
    S: float,
    k: float = GAMMA_AIR,
    R: float = R_AIR,
    b_lam: float = B_LAMINAR,
) -> float:
    r"""Mass flow through an isentropic nozzle (Saint-Venant and Wantzel) of effective area S.

    .. math::

        q_m = S\,C_1 \frac{p_1}{\sqrt{T_1}} \quad (r \le b_{cr}), \qquad
        q_m = S\,C_2 \frac{p_1}{\sqrt{T_1}} r^{1/k}\sqrt{1 - r^{(k-1)/k}} \quad (r > b_{cr})

    with :math:`C_1 = \sqrt{k/R\,(2/(k+1))^{(k+1)/(k-1)}}`,
    :math:`C_2 = \sqrt{2k/(R(k-1))}` and :math:`b_{cr} = (2/(k+1))^{k/(k-1)}`;
    linear in ``1 - r`` above ``b_lam``.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    S : float
        Effective flow area Cd*A [m^2]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]
    b_lam : float
        Pressure ratio where the laminar region starts [-]

    Returns
    -------
    float
        Mass flow from the upstream to the downstream side [kg/s]

    References
    ----------
    Beater, P. (2007), Pneumatic Drives, Springer, ch. 2; CKD technical manual.

    Examples
    --------
    Choked flow through 1 mm^2 from 7 bar abs at 293.15 K:

    >>> round(nozzle_mass_flow(7e5, 293.15, 1e5, 1e-6) * 1e3, 4)
    1.6523
    """
    if p1 <= 0.0 or p2 >= p1:
        return 0.0
    c1 = math.sqrt(k / R * (2.0 / (k + 1.0)) ** ((k + 1.0) / (k - 1.0)))
    c2 = math.sqrt(2.0 * k / (R * (k - 1.0)))
    b_cr = (2.0 / (k + 1.0)) ** (k / (k - 1.0))
    r = p2 / p1
    scale = S * p1 / math.sqrt(T1)
    if r <= b_cr:
        return scale * c1
    if r <= b_lam:
        return scale * c2 * r ** (1.0 / k) * math.sqrt(1.0 - r ** ((k - 1.0) / k))
    q_lam = scale * c2 * b_lam ** (1.0 / k) * math.sqrt(1.0 - b_lam ** ((k - 1.0) / k))
    return q_lam * (1.0 - r) / (1.0 - b_lam)


@jitable
def seed_mass_flow(
    p1: float, T1: float, p2: float, A: float, R: float = R_AIR, b_lam: float = B_LAMINAR
) -> float:
    r"""Mass flow of the seed paper's Eq. 9, with the mean density of both sides.

    .. math::

        q_m = A \sqrt{2 \bar\rho (p_1 - p_2)}, \qquad \bar\rho = \frac{p_1 + p_2}{2 R T_1}

    It has no choking, so it overstates large-ratio flows; linear in ``1 - r``
    above ``b_lam``.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    A : float
        Flow area [m^2]
    R : float
        Specific gas constant [J/(kg K)]
    b_lam : float
        Pressure ratio where the linear region starts [-]

    Returns
    -------
    float
        Mass flow from the upstream to the downstream side [kg/s]

    References
    ----------
    "Control of a pneumatic cylinder" (the seed paper), Eq. 9.

    Examples
    --------
    >>> round(seed_mass_flow(2e5, 293.15, 1e5, 1e-6) * 1e3, 4)
    0.5971
    """
    if p1 <= 0.0 or p2 >= p1:
        return 0.0
    r = p2 / p1
    if r > b_lam:
        p2l = b_lam * p1
        q_lam = A * math.sqrt((p1 + p2l) / (R * T1) * (p1 - p2l))
        return q_lam * (1.0 - r) / (1.0 - b_lam)
    return A * math.sqrt((p1 + p2) / (R * T1) * (p1 - p2))


@jitable
def one_way_flow(
    law: int,
    p1: float,
    T1: float,
    p2: float,
    C: float,
    b: float,
    m: float,
    dpc: float,
    area: float,
    rho0: float,
    T0: float,
    b_lam: float,
    k: float,
    R: float,
) -> float:
    """Mass flow from side 1 to side 2 (``p1 >= p2``) by the law coded in ``law``.

    Parameters
    ----------
    law : int
        ``LAW_ISO6358``, ``LAW_NOZZLE`` or ``LAW_SEED`` [-]
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure [Pa]
    C : float
        Sonic conductance (ISO 6358) [m^3/(s Pa)]
    b : float
        Critical pressure ratio (ISO 6358) [-]
    m : float
        Subsonic index (ISO 6358) [-]
    dpc : float
        Cracking pressure (ISO 6358) [Pa]
    area : float
        Effective area (nozzle) or flow area (seed law) [m^2]
    rho0 : float
        Reference density [kg/m^3]
    T0 : float
        Reference temperature [K]
    b_lam : float
        Start of the laminar region [-]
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
    >>> one_way_flow(LAW_ISO6358, 7e5, 293.15, 1e5, 4e-8, 0.3, 0.5, 0.0, 0.0,
    ...              1.185, 293.15, 0.999, 1.4, 287.05) == 4e-8 * 1.185 * 7e5
    True
    """
    if law == LAW_NOZZLE:
        return nozzle_mass_flow(p1, T1, p2, area, k, R, b_lam)
    if law == LAW_SEED:
        return seed_mass_flow(p1, T1, p2, area, R, b_lam)
    return iso6358_mass_flow(p1, T1, p2, C, b, m, dpc, rho0, T0, b_lam)


@jitable
def restriction_flow(
    law: int,
    pa: float,
    Ta: float,
    pb: float,
    Tb: float,
    C: float,
    b: float,
    m: float,
    dpc: float,
    area: float,
    rho0: float,
    T0: float,
    b_lam: float,
    k: float,
    R: float,
) -> tuple[float, float]:
    """Signed mass flow from side a to side b, and the temperature the gas carries.

    The flow goes from the higher to the lower pressure; the gas carries the
    temperature of the side it leaves.  ``restriction_flow`` with the sides
    swapped returns the negated flow (antisymmetry).

    Parameters
    ----------
    law : int
        Flow law code (see :func:`one_way_flow`) [-]
    pa : float
        Absolute pressure on side a [Pa]
    Ta : float
        Gas temperature on side a [K]
    pb : float
        Absolute pressure on side b [Pa]
    Tb : float
        Gas temperature on side b [K]
    C : float
        Sonic conductance [m^3/(s Pa)]
    b : float
        Critical pressure ratio [-]
    m : float
        Subsonic index [-]
    dpc : float
        Cracking pressure [Pa]
    area : float
        Effective or flow area for the nozzle and seed laws [m^2]
    rho0 : float
        Reference density [kg/m^3]
    T0 : float
        Reference temperature [K]
    b_lam : float
        Start of the laminar region [-]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    tuple of float
        Mass flow from a to b (negative from b to a) [kg/s] and the temperature of
        the flowing gas [K]

    Examples
    --------
    >>> q, T = restriction_flow(0, 1e5, 293.15, 7e5, 350.0, 4e-8, 0.3, 0.5, 0.0, 0.0,
    ...                         1.185, 293.15, 0.999, 1.4, 287.05)
    >>> q < 0, T
    (True, 350.0)
    """
    if pa >= pb:
        q = one_way_flow(law, pa, Ta, pb, C, b, m, dpc, area, rho0, T0, b_lam, k, R)
        return q, Ta
    q = one_way_flow(law, pb, Tb, pa, C, b, m, dpc, area, rho0, T0, b_lam, k, R)
    return -q, Tb


# ---------------------------------------------------------------------------------------
# Partial derivatives of the laws above, for the kernel's analytic Jacobian.  Every law is
# proportional to its conductance or area, so its derivative by the opening that scales
# them is q / opening; the functions below give the derivatives by the pressures and the
# upstream temperature.


@jitable
def iso6358_mass_flow_partials(
    p1: float,
    T1: float,
    p2: float,
    C: float,
    b: float,
    m: float = 0.5,
    dpc: float = 0.0,
    rho0: float = RHO_ANR,
    T0: float = T_ANR,
    b_lam: float = B_LAMINAR,
) -> tuple[float, float, float, float]:
    r""":func:`iso6358_mass_flow` and its partial derivatives, regime by regime.

    Choked, :math:`q = q_c = C \rho_0 p_1 \sqrt{T_0/T_1}`; subsonic,
    :math:`q = q_c (1 - s^2)^m` with :math:`s = (r - b)/(r_{max} - b)`; laminar, the
    straight line :math:`q = q_c\,(1 - c^2)^m (r_{max} - r) / ((1 - c)(r_{max} - b))`
    with :math:`c = (b_{lam} - b)/(1 - b)`; :math:`r = p_2/p_1`,
    :math:`r_{max} = 1 - \Delta p_c / p_1`.  Every regime is :math:`\propto T_1^{-1/2}`.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    C : float
        Sonic conductance [m^3/(s Pa)]
    b : float
        Critical pressure ratio, 0 <= b < 1 [-]
    m : float
        Subsonic index [-]
    dpc : float
        Cracking pressure [Pa]
    rho0 : float
        Reference density [kg/m^3]
    T0 : float
        Reference temperature [K]
    b_lam : float
        Pressure ratio where the laminar region starts (1989 form) [-]

    Returns
    -------
    tuple of float
        q [kg/s], dq/dp1 [kg/(s Pa)], dq/dT1 [kg/(s K)], dq/dp2 [kg/(s Pa)]

    Examples
    --------
    >>> q, dp1, dT1, dp2 = iso6358_mass_flow_partials(7e5, 293.15, 1e5, 1e-8, 0.3)
    >>> dp2 == 0.0 and abs(dp1 * 7e5 - q) < 1e-15
    True
    """
    # at equal pressures without a cracking pressure the slopes are the laminar line's
    if p1 <= 0.0 or p2 > p1:
        return 0.0, 0.0, 0.0, 0.0
    r_max = 1.0 - dpc / p1
    r = p2 / p1
    if r > r_max or (r == r_max and dpc > 0.0):
        return 0.0, 0.0, 0.0, 0.0
    q_choked = C * rho0 * p1 * math.sqrt(T0 / T1)
    if r <= b:
        return q_choked, q_choked / p1, -0.5 * q_choked / T1, 0.0
    span = r_max - b
    dspan_dp1 = dpc / (p1 * p1)
    dr_dp1 = -r / p1
    r_lam = b + (b_lam - b) / (1.0 - b) * span
    if r <= r_lam:
        s = (r - b) / span
        g = _power(1.0 - s * s, m)
        dg_ds = -2.0 * m * s * g / (1.0 - s * s)
        ds_dp1 = dr_dp1 / span - s / span * dspan_dp1
        ds_dp2 = 1.0 / (p1 * span)
        q = q_choked * g
        return (q, q / p1 + q_choked * dg_ds * ds_dp1, -0.5 * q / T1,
                q_choked * dg_ds * ds_dp2)
    c = (b_lam - b) / (1.0 - b)
    gain = _power(1.0 - c * c, m) / (1.0 - c)
    line = (r_max - r) / span
    q = q_choked * gain * line
    dline_dp1 = (dspan_dp1 - dr_dp1) / span - line / span * dspan_dp1
    dline_dp2 = -1.0 / (p1 * span)
    return (q, q / p1 + q_choked * gain * dline_dp1, -0.5 * q / T1,
            q_choked * gain * dline_dp2)


@jitable
def nozzle_mass_flow_partials(
    p1: float,
    T1: float,
    p2: float,
    S: float,
    k: float = GAMMA_AIR,
    R: float = R_AIR,
    b_lam: float = B_LAMINAR,
) -> tuple[float, float, float, float]:
    r""":func:`nozzle_mass_flow` and its partial derivatives.

    With :math:`q = S p_1 T_1^{-1/2} \psi(r)`, :math:`r = p_2/p_1`:
    :math:`\partial q/\partial p_1 = q/p_1 - S T_1^{-1/2} r \psi'(r)`,
    :math:`\partial q/\partial p_2 = S T_1^{-1/2} \psi'(r)`,
    :math:`\partial q/\partial T_1 = -q/(2 T_1)`; :math:`\psi' = 0` choked,
    :math:`\psi = C_2 r^{1/k}\sqrt{1 - r^{(k-1)/k}}` subsonic, and linear in r laminar.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    S : float
        Effective flow area Cd*A [m^2]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]
    b_lam : float
        Pressure ratio where the laminar region starts [-]

    Returns
    -------
    tuple of float
        q [kg/s], dq/dp1 [kg/(s Pa)], dq/dT1 [kg/(s K)], dq/dp2 [kg/(s Pa)]

    Examples
    --------
    >>> nozzle_mass_flow_partials(7e5, 293.15, 1e5, 1e-6)[3]
    0.0
    """
    # at equal pressures: the laminar line's slopes
    if p1 <= 0.0 or p2 > p1:
        return 0.0, 0.0, 0.0, 0.0
    c1 = math.sqrt(k / R * (2.0 / (k + 1.0)) ** ((k + 1.0) / (k - 1.0)))
    c2 = math.sqrt(2.0 * k / (R * (k - 1.0)))
    b_cr = (2.0 / (k + 1.0)) ** (k / (k - 1.0))
    e = (k - 1.0) / k
    r = p2 / p1
    unit = S / math.sqrt(T1)
    if r <= b_cr:
        q = unit * p1 * c1
        return q, q / p1, -0.5 * q / T1, 0.0
    if r <= b_lam:
        root = math.sqrt(1.0 - r**e)
        psi = c2 * r ** (1.0 / k) * root
        dpsi = c2 * (r ** (1.0 / k - 1.0) / k * root
                     - r ** (1.0 / k) * e * r ** (e - 1.0) / (2.0 * root))
    else:
        psi_lam = c2 * b_lam ** (1.0 / k) * math.sqrt(1.0 - b_lam**e)
        psi = psi_lam * (1.0 - r) / (1.0 - b_lam)
        dpsi = -psi_lam / (1.0 - b_lam)
    q = unit * p1 * psi
    return q, q / p1 - unit * r * dpsi, -0.5 * q / T1, unit * dpsi


@jitable
def seed_mass_flow_partials(
    p1: float, T1: float, p2: float, A: float, R: float = R_AIR, b_lam: float = B_LAMINAR
) -> tuple[float, float, float, float]:
    r""":func:`seed_mass_flow` and its partial derivatives.

    :math:`q = A\sqrt{(p_1^2 - p_2^2)/(R T_1)}`:
    :math:`\partial q/\partial p_1 = q p_1/(p_1^2 - p_2^2)`,
    :math:`\partial q/\partial p_2 = -q p_2/(p_1^2 - p_2^2)`; in the linear region
    :math:`q = q_{lam}(p_1, T_1)(1 - r)/(1 - b_{lam})` with :math:`q_{lam} \propto p_1`;
    :math:`\partial q/\partial T_1 = -q/(2 T_1)` in both.

    Parameters
    ----------
    p1 : float
        Upstream absolute pressure [Pa]
    T1 : float
        Upstream gas temperature [K]
    p2 : float
        Downstream absolute pressure, at most ``p1`` [Pa]
    A : float
        Flow area [m^2]
    R : float
        Specific gas constant [J/(kg K)]
    b_lam : float
        Pressure ratio where the linear region starts [-]

    Returns
    -------
    tuple of float
        q [kg/s], dq/dp1 [kg/(s Pa)], dq/dT1 [kg/(s K)], dq/dp2 [kg/(s Pa)]

    Examples
    --------
    >>> q, dp1, dT1, dp2 = seed_mass_flow_partials(2e5, 293.15, 1e5, 1e-6)
    >>> round(dp1 / -dp2, 6)
    2.0
    """
    # at equal pressures: the linear region's slopes
    if p1 <= 0.0 or p2 > p1:
        return 0.0, 0.0, 0.0, 0.0
    r = p2 / p1
    if r > b_lam:
        p2l = b_lam * p1
        q_lam = A * math.sqrt((p1 + p2l) / (R * T1) * (p1 - p2l))
        slope = q_lam / (p1 * (1.0 - b_lam))  # -dq/dp2
        q = q_lam * (1.0 - r) / (1.0 - b_lam)
        return q, q / p1 + slope * r, -0.5 * q / T1, -slope
    q = A * math.sqrt((p1 + p2) / (R * T1) * (p1 - p2))
    diff = p1 * p1 - p2 * p2
    return q, q * p1 / diff, -0.5 * q / T1, -q * p2 / diff


@jitable
def one_way_flow_partials(
    law: int,
    p1: float,
    T1: float,
    p2: float,
    C: float,
    b: float,
    m: float,
    dpc: float,
    area: float,
    rho0: float,
    T0: float,
    b_lam: float,
    k: float,
    R: float,
) -> tuple[float, float, float, float]:
    """:func:`one_way_flow` and its partial derivatives (the parameters are its own).

    Returns
    -------
    tuple of float
        q [kg/s], dq/dp1 [kg/(s Pa)], dq/dT1 [kg/(s K)], dq/dp2 [kg/(s Pa)]

    Examples
    --------
    >>> one_way_flow_partials(LAW_SEED, 2e5, 293.15, 1e5, 0.0, 0.0, 0.5, 0.0, 1e-6,
    ...                       1.185, 293.15, 0.999, 1.4, 287.05)[0] > 0
    True
    """
    if law == LAW_NOZZLE:
        return nozzle_mass_flow_partials(p1, T1, p2, area, k, R, b_lam)
    if law == LAW_SEED:
        return seed_mass_flow_partials(p1, T1, p2, area, R, b_lam)
    return iso6358_mass_flow_partials(p1, T1, p2, C, b, m, dpc, rho0, T0, b_lam)


@jitable
def restriction_flow_partials(
    law: int,
    pa: float,
    Ta: float,
    pb: float,
    Tb: float,
    C: float,
    b: float,
    m: float,
    dpc: float,
    area: float,
    rho0: float,
    T0: float,
    b_lam: float,
    k: float,
    R: float,
) -> tuple[float, float, float, float, float, float]:
    """:func:`restriction_flow` and the partial derivatives of its flow (its parameters).

    Returns
    -------
    tuple of float
        q from a to b [kg/s], the temperature it carries [K], dq/dpa [kg/(s Pa)],
        dq/dTa [kg/(s K)], dq/dpb [kg/(s Pa)], dq/dTb [kg/(s K)]

    Examples
    --------
    >>> out = restriction_flow_partials(0, 1e5, 293.15, 7e5, 350.0, 4e-8, 0.3, 0.5, 0.0,
    ...                                 0.0, 1.185, 293.15, 0.999, 1.4, 287.05)
    >>> out[2] == 0.0, out[3] == 0.0, out[4] < 0.0  # choked from b: only pb counts
    (True, True, True)
    """
    if pa >= pb:
        q, d1, dT, d2 = one_way_flow_partials(law, pa, Ta, pb, C, b, m, dpc, area, rho0, T0,
                                              b_lam, k, R)
        return q, Ta, d1, dT, d2, 0.0
    q, d1, dT, d2 = one_way_flow_partials(law, pb, Tb, pa, C, b, m, dpc, area, rho0, T0,
                                          b_lam, k, R)
    return -q, Tb, -d2, 0.0, -d1, -dT
