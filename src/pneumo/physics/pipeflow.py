"""Compressible pipe flow with wall friction, valid at every pressure ratio.

The steady isothermal flow of a perfect gas through a straight tube of constant
bore, the acceleration term kept, with friction choking (Shapiro, *The Dynamics
and Thermodynamics of Compressible Fluid Flow*, vol. 1, ch. 6.3; White, *Fluid
Mechanics*, 7th ed., Sec. 9.7).  The momentum equation integrated along a pipe
of length L at a constant mass flux G = q/A, with the Darcy friction factor f
constant along it (Re = G d / mu is, for mu at the one temperature):

.. math:: p_1^2 - p_2^2 = G^2 R T \\left[ f L / d + 2 \\ln(p_1 / p_2) \\right]

The right side's second term is the acceleration of the gas as it expands.
The flow is largest when the outlet velocity is the isothermal sound speed
:math:`\\sqrt{R T}`; at a lower back pressure the flow stays at that maximum and
the gas leaves at the critical pressure (friction choking).

The same balance gives the rate of change of the flow in a segment with gas
inertia (:func:`segment_flow_rate`): the distributed lines of
:mod:`pneumo.components.lines`.  Friction factors: laminar 64/Re, turbulent
Colebrook-White, a smooth blend in between (:func:`friction_factor`).
"""

from __future__ import annotations

import math

from pneumo._jit import jitable
from pneumo.physics.pipe_regimes import (
    COLEBROOK_C,
    HALLEY_TOLERANCE,
    RE_LAMINAR,
    RE_TURBULENT,
    choked_turbulent,
    choking_z_start,
    subsonic_blend_reynolds,
    subsonic_laminar_flux,
    subsonic_turbulent_x,
)


@jitable
def colebrook(Re: float, rel_roughness: float) -> tuple[float, float]:
    r"""Darcy friction factor of turbulent pipe flow by the Colebrook-White equation.

    :math:`1/\sqrt f = -2 \log_{10}\left(\epsilon/(3.7 d) + 2.51/(Re \sqrt f)\right)`
    (Colebrook, J. Inst. Civ. Eng. 11, 1939), solved by Halley's method from the
    explicit Swamee-Jain estimate (J. Hydraul. Div. 102, 1976) to round-off (two
    steps), and its
    slope :math:`d\ln f/d\ln Re` by implicit differentiation.

    Parameters
    ----------
    Re : float
        Reynolds number [-]
    rel_roughness : float
        Wall roughness over the inner diameter [-]

    Returns
    -------
    tuple of float
        Darcy friction factor [-] and its slope d ln f / d ln Re [-]

    Examples
    --------
    >>> f, slope = colebrook(1e5, 0.0)
    >>> round(f, 5), round(slope, 3)
    (0.01799, -0.209)
    """
    a = rel_roughness / 3.7
    b = 2.51 / Re
    c = COLEBROOK_C
    x = -c * math.log(a + 5.74 / Re**0.9)  # Swamee-Jain, 1/sqrt(f)
    for _ in range(20):
        arg = a + b * x
        g = x + c * math.log(arg)
        cb = c * b / arg
        dg = 1.0 + cb
        # Halley's step (g'' = -c b^2/arg^2): from Swamee-Jain's 1 % two steps
        step = g / dg / (1.0 + 0.5 * g * cb * b / (arg * dg * dg))
        x -= step
        if abs(step) < HALLEY_TOLERANCE * x:
            break
    arg = a + b * x
    dx = c * b * x / arg / (1.0 + c * b / arg)  # dx/d ln Re
    return 1.0 / (x * x), -2.0 * dx / x


@jitable
def friction_slope(Re: float, rel_roughness: float) -> tuple[float, float]:
    r"""Darcy friction factor of a straight tube at every Reynolds number, and its slope.

    Laminar :math:`f = 64/Re` up to Re = 2300 (Hagen-Poiseuille), Colebrook-White
    (:func:`colebrook`) from Re = 4000, and in between the blend
    :math:`(1 - w) 64/Re + w f_{CW}` with the smoothstep
    :math:`w = 3 s^2 - 2 s^3`, :math:`s = (Re - 2300)/1700`: continuous with a
    continuous slope (where the flow turns turbulent is not predictable; the blend
    only joins the two laws, in the spirit of Churchill, Chem. Eng. 84, 1977).

    Parameters
    ----------
    Re : float
        Reynolds number [-]
    rel_roughness : float
        Wall roughness over the inner diameter [-]

    Returns
    -------
    tuple of float
        Darcy friction factor [-] and its slope d ln f / d ln Re [-]

    Examples
    --------
    >>> friction_slope(1000.0, 0.0)
    (0.064, -1.0)
    """
    Re = max(Re, 1e-9)
    if Re <= RE_LAMINAR:
        return 64.0 / Re, -1.0
    turbulent, slope = colebrook(Re, rel_roughness)
    if Re >= RE_TURBULENT:
        return turbulent, slope
    span = RE_TURBULENT - RE_LAMINAR
    s = (Re - RE_LAMINAR) / span
    w = s * s * (3.0 - 2.0 * s)
    dw = 6.0 * s * (1.0 - s) * Re / span  # dw / d ln Re
    laminar = 64.0 / Re
    f = (1.0 - w) * laminar + w * turbulent
    df = -(1.0 - w) * laminar + w * turbulent * slope + dw * (turbulent - laminar)
    return f, df / f


@jitable
def friction_factor(Re: float, rel_roughness: float) -> float:
    """Darcy friction factor at every Reynolds number (:func:`friction_slope`).

    Parameters
    ----------
    Re : float
        Reynolds number [-]
    rel_roughness : float
        Wall roughness over the inner diameter [-]

    Returns
    -------
    float
        Darcy friction factor [-]

    Examples
    --------
    >>> round(friction_factor(3000.0, 0.0), 4)
    0.0295
    """
    return friction_slope(Re, rel_roughness)[0]


@jitable
def choking_z(K: float, z: float) -> float:
    r"""The square :math:`z = (p_1/p_2^*)^2` of the pressure ratio at which isothermal pipe
    flow chokes.

    With the outlet velocity at the isothermal sound speed :math:`\sqrt{RT}` the
    isothermal balance gives :math:`z - 1 - \ln z = f L/d` (Shapiro, Eq. 6.52);
    solved by Newton's method (from :func:`choking_z_start` unless a start is given),
    which converges from above because the left side is convex in z.

    Parameters
    ----------
    K : float
        Friction length f L / d of the pipe [-]
    z : float
        A start, or 0 for :func:`choking_z_start` [-]

    Returns
    -------
    float
        z [-]

    Examples
    --------
    >>> round(1.0 / choking_z(10.0, 0.0) ** 0.5, 4)
    0.2711
    """
    K = max(K, 1e-300)
    if z <= 1.0:
        z = choking_z_start(K)
    for _ in range(60):
        step = (z - 1.0 - math.log(z) - K) / (1.0 - 1.0 / z)
        z -= step
        if abs(step) < 1e-6 * z:
            break
    return z


@jitable
def critical_pressure_ratio(K: float) -> float:
    """Outlet over inlet pressure at which isothermal pipe flow chokes (:func:`choking_z`).

    Parameters
    ----------
    K : float
        Friction length f L / d of the pipe [-]

    Returns
    -------
    float
        Critical pressure ratio :math:`p_2^*/p_1` [-]

    Examples
    --------
    >>> round(critical_pressure_ratio(10.0), 4)
    0.2711
    """
    return 1.0 / math.sqrt(choking_z(K, 0.0))


@jitable
def isothermal_pipe_flow(p1: float, p2: float, T: float, d: float, L: float,
                         roughness: float, mu: float, R: float) -> float:
    r"""Steady mass flow of a gas through a pipe, isothermal, at any pressure ratio.

    Solves :math:`p_1^2 - p_2^2 = G^2 R T [f(Re) L/d + 2\ln(p_1/p_2)]` for the mass
    flux G with :math:`Re = G d/\mu`, the outlet pressure held at or above the
    critical one (:func:`choking_z`): friction choking, where the flux is
    :math:`p_1/\sqrt{z R T}`.  Sources: Shapiro (1953) ch. 6.3, White, *Fluid
    Mechanics* Sec. 9.7.

    The balance is monotonic in G, so a regime's solution that falls in its own
    regime is the solution.  Tried in turn: laminar with the outlet subsonic (a
    closed form), turbulent subsonic (Colebrook in the pipe's terms), turbulent
    choked, the blend subsonic (:mod:`pneumo.physics.pipe_regimes`); what none of
    them holds (a laminar choked flow, the blend choked) goes to
    :func:`isothermal_flux_by_iteration`.

    Parameters
    ----------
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
    float
        Mass flow from side 1 to side 2, 0 when ``p1 <= p2`` [kg/s]

    Examples
    --------
    >>> q = isothermal_pipe_flow(7e5, 1e5, 293.15, 0.01, 2.0, 0.0, 1.813e-5, 287.05)
    >>> round(q * 1e3, 1)
    83.0
    """
    if p1 <= p2:
        return 0.0
    area = 0.25 * math.pi * d * d
    RT = R * T
    L_d = L / d
    A = 2.0 * math.log1p((p1 - p2) / p2)  # ln z2, z2 the squared pressure ratio
    ratio = p1 / p2
    # the friction length at which this pressure ratio just chokes the pipe
    choke = ratio * ratio - 1.0 - A
    N = (p1 - p2) * (p1 + p2) / RT
    re_per_flux = d / mu
    G = subsonic_laminar_flux(N, A, 64.0 * L_d / re_per_flux)
    if G * re_per_flux <= RE_LAMINAR:
        if 64.0 * L_d / (G * re_per_flux) >= choke:
            return G * area
    else:
        rootN = math.sqrt(N)
        a = roughness / (3.7 * d)
        x = subsonic_turbulent_x(N, A, L_d, a, 2.51 / (re_per_flux * rootN))
        G = x * rootN / math.sqrt(L_d + A * x * x)
        if G * re_per_flux >= RE_TURBULENT:
            if L_d / (x * x) >= choke:
                return G * area
            # choked; at least as turbulent as the subsonic flow it exceeds
            x, z = choked_turbulent(L_d, a, 2.51 * math.sqrt(RT) / (re_per_flux * p1), x)
            if L_d / (x * x) < choke:
                return p1 / math.sqrt(z * RT) * area
        else:
            lam = subsonic_laminar_flux(N, A, 64.0 * L_d / re_per_flux) * re_per_flux
            Re, f = subsonic_blend_reynolds(N * re_per_flux * re_per_flux, A, L_d, a,
                                            max(RE_LAMINAR, G * re_per_flux),
                                            min(RE_TURBULENT, lam), x)
            if Re > 0.0 and f * L_d >= choke:
                return Re / re_per_flux * area
    return isothermal_flux_by_iteration(p1, p2, T, d, L, roughness, mu, R) * area


@jitable
def isothermal_flux_by_iteration(p1: float, p2: float, T: float, d: float, L: float,
                                 roughness: float, mu: float, R: float) -> float:
    r"""Mass flux of :func:`isothermal_pipe_flow` by iteration on the flow, for every
    regime.

    :math:`u = \ln G` is found by Newton's method on :math:`u = \phi(u)`, the law's
    :math:`\ln G` at the friction factor of :math:`e^u` (:func:`friction_slope`),
    whose slope is :math:`-\tfrac12 K\,(d\ln f/d\ln Re)/(K + 2\ln(p_1/p_2))`
    choked or not; the choked flux is :math:`p_1/\sqrt{z R T}` with z of
    :func:`choking_z`.  The regime solvers of :func:`isothermal_pipe_flow` do not
    reach laminar choked flows nor the blend choked; this does.

    Parameters
    ----------
    p1 : float
        Inlet (higher) pressure [Pa]
    p2 : float
        Outlet (lower) pressure [Pa]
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
    float
        Mass flux [kg/(s m^2)]

    Examples
    --------
    >>> G = isothermal_flux_by_iteration(7e5, 1e5, 293.15, 0.01, 2.0, 0.0, 1.813e-5, 287.05)
    >>> round(G * 0.25 * math.pi * 1e-4 * 1e3, 1)
    83.0
    """
    RT = R * T
    ln_z2 = 2.0 * math.log1p((p1 - p2) / p2)
    z2 = (p1 / p2) ** 2
    half_ln_N = 0.5 * math.log((p1 - p2) * (p1 + p2) / RT)
    ln_p1 = math.log(p1) - 0.5 * math.log(RT)
    # start: a Blasius-like friction factor of 0.02
    u = half_ln_N - 0.5 * math.log(0.02 * L / d + ln_z2)
    z = 0.0
    for _ in range(50):
        f, slope = friction_slope(math.exp(u) * d / mu, roughness / d)
        K = f * L / d
        if z2 - 1.0 - ln_z2 > K:
            # choked: the outlet sits at the critical pressure
            z = choking_z(K, z if z > 1.0 else 0.0)
            A = math.log(z)
            phi = ln_p1 - 0.5 * A
        else:
            A = ln_z2
            phi = half_ln_N - 0.5 * math.log(K + A)
        step = (u - phi) / (1.0 + 0.5 * K * slope / (K + A))
        u -= step
        # Newton converges quadratically: after a step of 1e-6 the error is below 1e-12
        if abs(step) < 1e-6:
            break
    return math.exp(u)


@jitable
def segment_flow_rate(q: float, pa: float, pb: float, T: float, d: float, L: float,
                      roughness: float, mu: float, R: float) -> float:
    r"""Rate of change of the mass flow through a pipe segment with gas inertia.

    The momentum balance of the gas in a segment of length L and bore area A,
    from node a to node b, mass flow q (positive a to b):

    .. math:: \frac{L}{A}\frac{dq}{dt} = p_a - p_b - \frac{R T}{(p_a + p_b) A^2}
              \left[ f \frac{L}{d} q |q| + 2 q^2 \ln\frac{p_a}{p_b} \right]

    the pressure force, the wall friction (Darcy-Weisbach at the mean density
    :math:`(p_a+p_b)/(2RT)`) and the change of the momentum flux :math:`q^2/(\rho A)`
    across the segment (in the exact integral form of the isothermal law, so that
    the steady state is :func:`isothermal_pipe_flow` of the segment).  The lower of
    the two pressures is held at or above the critical one for the segment's
    friction length (friction choking, :func:`critical_pressure_ratio`).  Sources:
    Shapiro (1953) Eq. 6.3 (the momentum equation); Krus, Weddfelt and Palmberg,
    ASME J. Dyn. Sys. 116 (1994) for lines as chains of capacitive and inertial
    elements.

    Parameters
    ----------
    q : float
        Mass flow from a to b [kg/s]
    pa : float
        Pressure at node a [Pa]
    pb : float
        Pressure at node b [Pa]
    T : float
        Gas temperature (of the upstream node) [K]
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
    float
        dq/dt [kg/s^2]

    Examples
    --------
    >>> segment_flow_rate(0.0, 2e5, 1e5, 293.15, 0.01, 1.0, 0.0, 1.8e-5, 287.05) > 0
    True
    """
    A = 0.25 * math.pi * d * d
    K = friction_factor(abs(q) * d / (A * mu), roughness / d) * L / d
    # friction-choked only beyond the critical ratio, z - 1 - ln z > K with z the square
    # of the pressure ratio (the left side grows with z): the Newton solve of the
    # critical ratio is done only then, not at every evaluation
    z = (pa / pb) ** 2 if pa >= pb else (pb / pa) ** 2
    if z - 1.0 - math.log(z) > K:
        r = critical_pressure_ratio(K)
        if pa >= pb:
            pb = max(pb, r * pa)
        else:
            pa = max(pa, r * pb)
    drop = R * T / ((pa + pb) * A * A) * (K * q * abs(q) + 2.0 * q * q * math.log(pa / pb))
    return A / L * (pa - pb - drop)
