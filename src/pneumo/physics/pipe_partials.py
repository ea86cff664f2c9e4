"""Partial derivatives of the pipe laws, by implicit differentiation of their solutions.

The lumped pipe laws (:func:`~pneumo.physics.pipeflow.isothermal_pipe_flow`,
:func:`~pneumo.physics.fanno.fanno_pipe_flow`) are the roots of a residual
:math:`R(u; p_1, p_2, T, \\mu) = 0` in :math:`u = \\ln G`.  Whatever iteration finds the
root, its derivatives follow from the root alone:

.. math:: \\frac{\\partial u}{\\partial x}
          = -\\frac{\\partial R/\\partial x}{\\partial R/\\partial u},
          \\qquad \\frac{\\partial q}{\\partial x} = q \\frac{\\partial u}{\\partial x},

so each function here takes the converged flow and re-derives the regime (friction factor,
choked or not) from it.  The segment law with gas inertia
(:func:`~pneumo.physics.pipeflow.segment_flow_rate`) is explicit and is differentiated
directly, its friction choking included.
"""

from __future__ import annotations

import math

from pneumo._jit import jitable
from pneumo.physics.fanno import fanno_length, mach_squared
from pneumo.physics.pipeflow import RE_LAMINAR, choking_z, critical_pressure_ratio, friction_slope


@jitable
def laminar_limit_slope(p: float, T: float, d: float, L: float, mu: float, R: float
                        ) -> float:
    r"""Slope dq/dp1 = -dq/dp2 of the pipe laws at equal pressures [kg/(s Pa)].

    As the pressure difference vanishes the flow is laminar and slow,
    :math:`p_1^2 - p_2^2 = 64 \mu L R T\, G / d^2` (Hagen-Poiseuille at the mean density;
    the acceleration term is of second order in G), so
    :math:`\partial q/\partial p_1 = A\, 2 p\, d^2/(64 \mu L R T)`, isothermal and
    adiabatic alike (at low Mach number the static temperature is the stagnation one).

    Parameters
    ----------
    p : float
        The common pressure [Pa]
    T : float
        Gas temperature [K]
    d : float
        Inner diameter [m]
    L : float
        Length [m]
    mu : float
        Dynamic viscosity [Pa s]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    float
        dq/dp1 [kg/(s Pa)]

    Examples
    --------
    >>> laminar_limit_slope(1e5, 293.15, 0.004, 1.0, 1.8e-5, 287.05) > 0.0
    True
    """
    return 0.25 * math.pi * d * d * 2.0 * p * d * d / (64.0 * mu * L * R * T)


@jitable
def isothermal_pipe_flow_partials(q: float, p1: float, p2: float, T: float, d: float,
                                  L: float, roughness: float, mu: float, R: float
                                  ) -> tuple[float, float, float, float]:
    r"""Partial derivatives of :func:`~pneumo.physics.pipeflow.isothermal_pipe_flow` at its
    solution ``q``.

    Not choked, the residual is :math:`R = u - \tfrac12\ln\frac{p_1^2 - p_2^2}{R T}
    + \tfrac12 \ln(K + \ln z_2)`, :math:`z_2 = (p_1/p_2)^2`, :math:`K = f(Re) L/d`;
    choked, :math:`R = u - \ln p_1 + \tfrac12 \ln(R T) + \tfrac12 \ln z(K)` with
    :math:`z - 1 - \ln z = K`.  :math:`\partial K/\partial u = K\,d\ln f/d\ln Re` and
    :math:`\partial K/\partial \mu = -K\,(d\ln f/d\ln Re)/\mu`.

    Parameters
    ----------
    q : float
        The law's mass flow at these arguments [kg/s]
    p1 : float
        Inlet (higher) pressure [Pa]
    p2 : float
        Outlet pressure [Pa]
    T : float
        Gas temperature [K]
    d : float
        Inner diameter [m]
    L : float
        Length [m]
    roughness : float
        Wall roughness [m]
    mu : float
        Dynamic viscosity [Pa s]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    tuple of float
        dq/dp1 [kg/(s Pa)], dq/dp2 [kg/(s Pa)], dq/dT [kg/(s K)], dq/dmu [kg/(s Pa s)]

    Examples
    --------
    >>> from pneumo.physics.pipeflow import isothermal_pipe_flow
    >>> args = (7e5, 1e5, 293.15, 0.01, 2.0, 0.0, 1.813e-5, 287.05)
    >>> abs(isothermal_pipe_flow_partials(isothermal_pipe_flow(*args), *args)[1])  # choked
    0.0
    """
    if p1 == p2:
        slope = laminar_limit_slope(p1, T, d, L, mu, R)
        return slope, -slope, 0.0, 0.0
    if p1 < p2 or q <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    area = 0.25 * math.pi * d * d
    f, slope = friction_slope(q / area * d / mu, roughness / d)
    K = f * L / d
    z2 = (p1 / p2) ** 2
    ln_z2 = math.log(z2)
    if z2 - 1.0 - ln_z2 > K:
        # choked: the outlet pressure does not count
        den = choking_z(K, 0.0) - 1.0  # K + ln z
        dR_du = 1.0 + 0.5 * K * slope / den
        dR_dp1 = -1.0 / p1
        dR_dp2 = 0.0
    else:
        den = K + ln_z2
        dR_du = 1.0 + 0.5 * K * slope / den
        diff = p1 * p1 - p2 * p2
        dR_dp1 = -p1 / diff + 1.0 / (p1 * den)
        dR_dp2 = p2 / diff - 1.0 / (p2 * den)
    dR_dT = 0.5 / T
    dR_dmu = -0.5 * K * slope / (mu * den)
    scale = -q / dR_du
    return scale * dR_dp1, scale * dR_dp2, scale * dR_dT, scale * dR_dmu


@jitable
def fanno_pipe_flow_partials(q: float, p1: float, p2: float, T0: float, d: float, L: float,
                             roughness: float, mu: float, k: float, R: float
                             ) -> tuple[float, float, float, float]:
    r"""Partial derivatives of :func:`~pneumo.physics.fanno.fanno_pipe_flow` at its solution
    ``q``.

    The residual :math:`r = F(M_1^2) - F(M_2^2) - K` (:math:`F(M_2^2)` dropped when the
    outlet is sonic) with :math:`M^2(G, p)` of :func:`~pneumo.physics.fanno.mach_squared`,
    which depends on :math:`(G/p)^2 T_0` only: :math:`\partial M^2/\partial\ln p =
    -\partial M^2/\partial \ln G` and :math:`\partial M^2/\partial\ln T_0 =
    \tfrac12\,\partial M^2/\partial \ln G`.

    Parameters
    ----------
    q : float
        The law's mass flow at these arguments [kg/s]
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
        Dynamic viscosity [Pa s]
    k : float
        Ratio of specific heats [-]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    tuple of float
        dq/dp1 [kg/(s Pa)], dq/dp2 [kg/(s Pa)], dq/dT0 [kg/(s K)], dq/dmu [kg/(s Pa s)]

    Examples
    --------
    >>> from pneumo.physics.fanno import fanno_pipe_flow
    >>> args = (7e5, 1e5, 293.15, 0.01, 2.0, 0.0, 1.813e-5, 1.4, 287.05)
    >>> abs(fanno_pipe_flow_partials(fanno_pipe_flow(*args), *args)[1])  # choked
    0.0
    """
    if p1 == p2:
        slope = laminar_limit_slope(p1, T0, d, L, mu, R)
        return slope, -slope, 0.0, 0.0
    if p1 < p2 or q <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    G = q / (0.25 * math.pi * d * d)
    f, slope = friction_slope(G * d / mu, roughness / d)
    K = f * L / d
    M1, dM1 = mach_squared(G, p1, T0, k, R)
    g1 = fanno_length(M1, k)[1]
    M2, dM2 = mach_squared(G, p2, T0, k, R)
    g2 = fanno_length(M2, k)[1] if M2 < 1.0 else 0.0
    dr_du = g1 * dM1 - g2 * dM2 - K * slope
    if dr_du >= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    scale = -q / dr_du
    return (scale * (-g1 * dM1 / p1), scale * (g2 * dM2 / p2),
            scale * 0.5 * (g1 * dM1 - g2 * dM2) / T0, scale * K * slope / mu)


@jitable
def segment_flow_rate_partials(q: float, pa: float, pb: float, T: float, d: float, L: float,
                               roughness: float, mu: float, R: float
                               ) -> tuple[float, float, float, float, float, float]:
    r""":func:`~pneumo.physics.pipeflow.segment_flow_rate` and its partial derivatives.

    With :math:`c = R T/A^2`, :math:`S = p_a + p_b`, :math:`B = K q|q| + 2 q^2
    \ln(p_a/p_b)`, the rate is :math:`\frac{A}{L}(p_a - p_b - c B/S)`, the lower
    pressure replaced by the critical one :math:`r(K)\,p_{high}` when the segment is
    choked (:math:`dr/dK = -r/(2(z - 1))`).  :math:`\partial(K q|q|)/\partial q =
    (2 + d\ln f/d\ln Re)\,K |q|`, exactly :math:`64 A \mu L/d^2` while laminar (so at
    q = 0 as well).

    Parameters
    ----------
    q : float
        Mass flow from a to b [kg/s]
    pa : float
        Pressure at node a [Pa]
    pb : float
        Pressure at node b [Pa]
    T : float
        Gas temperature [K]
    d : float
        Inner diameter [m]
    L : float
        Segment length [m]
    roughness : float
        Wall roughness [m]
    mu : float
        Dynamic viscosity [Pa s]
    R : float
        Specific gas constant [J/(kg K)]

    Returns
    -------
    tuple of float
        dq/dt [kg/s^2] and its derivatives by q [1/s], pa and pb [kg/(s^2 Pa)], T
        [kg/(s^2 K)] and mu [kg/(s^2 Pa s)]

    Examples
    --------
    >>> out = segment_flow_rate_partials(0.0, 2e5, 1e5, 293.15, 0.01, 1.0, 0.0, 1.8e-5,
    ...                                  287.05)
    >>> round(out[2] * 1.0 / (0.25 * 3.141592653589793 * 0.01 ** 2), 6)  # A/L dp, no flow
    1.0
    """
    A = 0.25 * math.pi * d * d
    Re = abs(q) * d / (A * mu)
    f, slope = friction_slope(Re, roughness / d)
    K = f * L / d
    if Re <= RE_LAMINAR:
        dKqq_dq = 64.0 * A * mu * L / (d * d)
        dKqq_dmu = 64.0 * A * L * q / (d * d)
    else:
        dKqq_dq = (2.0 + slope) * K * abs(q)
        dKqq_dmu = -K * q * abs(q) * slope / mu
    # derivatives of the effective pressures (the lower one clipped when choked)
    dpa_a, dpa_b, dpa_q, dpa_mu = 1.0, 0.0, 0.0, 0.0
    dpb_a, dpb_b, dpb_q, dpb_mu = 0.0, 1.0, 0.0, 0.0
    z = (pa / pb) ** 2 if pa >= pb else (pb / pa) ** 2
    if z - 1.0 - math.log(z) > K:
        r = critical_pressure_ratio(K)
        dr_dK = -0.5 * r / (1.0 / (r * r) - 1.0)
        dK_dq = K * slope / q if q != 0.0 else 0.0
        dK_dmu = -K * slope / mu
        if pa >= pb:
            if r * pa > pb:
                pb = r * pa
                dpb_a, dpb_b = r, 0.0
                dpb_q, dpb_mu = pa * dr_dK * dK_dq, pa * dr_dK * dK_dmu
        elif r * pb > pa:
            pa = r * pb
            dpa_a, dpa_b = 0.0, r
            dpa_q, dpa_mu = pb * dr_dK * dK_dq, pb * dr_dK * dK_dmu
    c = R * T / (A * A)
    S = pa + pb
    ln_ab = math.log(pa / pb)
    B = K * q * abs(q) + 2.0 * q * q * ln_ab
    drop = c * B / S
    ddrop_pa = c * (2.0 * q * q / pa / S - B / (S * S))
    ddrop_pb = c * (-2.0 * q * q / pb / S - B / (S * S))
    ddrop_q = c / S * (dKqq_dq + 4.0 * q * ln_ab)
    ddrop_mu = c / S * dKqq_dmu
    g = A / L
    wa = g * (1.0 - ddrop_pa)  # by the effective pa
    wb = g * (-1.0 - ddrop_pb)  # by the effective pb
    return (g * (pa - pb - drop),
            -g * ddrop_q + wa * dpa_q + wb * dpb_q,
            wa * dpa_a + wb * dpb_a,
            wa * dpa_b + wb * dpb_b,
            g * drop / T * -1.0,
            -g * ddrop_mu + wa * dpa_mu + wb * dpb_mu)
