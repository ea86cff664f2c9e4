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

#: the laminar friction factor holds up to this Reynolds number [-]
RE_LAMINAR = 2300.0
#: Colebrook-White holds from this Reynolds number on [-]
RE_TURBULENT = 4000.0
#: Colebrook's 2/ln 10: 1/sqrt(f) = -COLEBROOK_C ln(eps/(3.7 d) + 2.51/(Re sqrt f))
COLEBROOK_C = 2.0 / math.log(10.0)
#: relative step of Halley's method (whose error falls with its cube, here with a
#: factor well below 1) after which the error is below 1e-12
HALLEY_TOLERANCE = 1e-4
#: relative step of Newton's method (whose error falls with its square, here with a
#: factor well below 1) after which the error is below 1e-12
NEWTON_TOLERANCE = 1e-6


@jitable
def colebrook(Re: float, rel_roughness: float) -> tuple[float, float]:
    r"""Darcy friction factor of turbulent pipe flow by the Colebrook-White equation.

    :math:`1/\sqrt f = -2 \log_{10}\left(\epsilon/(3.7 d) + 2.51/(Re \sqrt f)\right)`
    (Colebrook, J. Inst. Civ. Eng. 11, 1939), solved by Newton's method from the
    explicit Swamee-Jain estimate (J. Hydraul. Div. 102, 1976) to round-off (Halley's
    method: two steps), and its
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
def choking_z_start(K: float) -> float:
    r"""An estimate, within 0.5 %, of the root z > 1 of :math:`z - 1 - \ln z = K`
    (:func:`choking_z`).

    Below K = 2.5 the series of the root in :math:`q = \sqrt{2K}`,
    :math:`z = 1 + q + q^2/3 + q^3/36 - q^4/270` (the inverse of
    :math:`e^2/2 - e^3/3 + e^4/4 - \dots = K`, :math:`z = 1 + e`), above it the
    asymptotic :math:`z = \Lambda + \ln\Lambda + \ln\Lambda/\Lambda`,
    :math:`\Lambda = 1 + K` (of :math:`z = \Lambda + \ln z`).

    Parameters
    ----------
    K : float
        Friction length f L / d of the pipe [-]

    Returns
    -------
    float
        z [-]

    Examples
    --------
    >>> [abs(choking_z_start(K) / choking_z(K, 0.0) - 1.0) < 5e-3 for K in (0.1, 3.0, 30.0)]
    [True, True, True]
    """
    if K < 2.5:
        q = math.sqrt(2.0 * K)
        return 1.0 + q * (1.0 + q * (1.0 / 3.0 + q * (1.0 / 36.0 - q / 270.0)))
    lam = 1.0 + K
    ln_lam = math.log(lam)
    return lam + ln_lam * (1.0 + 1.0 / lam)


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
def subsonic_laminar_flux(N: float, A: float, B: float) -> float:
    r"""Mass flux of laminar isothermal pipe flow, the outlet subsonic: a closed form.

    With :math:`f = 64/Re`, the friction length is :math:`K = B/G`,
    :math:`B = 64 \mu L/d^2`, and the isothermal balance :math:`G^2 (K + A) = N`
    is the quadratic :math:`A G^2 + B G - N = 0`, whose positive root is taken in
    the form that does not cancel when A is small.

    Parameters
    ----------
    N : float
        :math:`(p_1^2 - p_2^2)/(R T)` [kg^2/(s^2 m^4)]
    A : float
        The acceleration term :math:`2 \ln(p_1/p_2)` [-]
    B : float
        :math:`64 \mu L / d^2` [kg/(s m^2)]

    Returns
    -------
    float
        Mass flux G [kg/(s m^2)]

    Examples
    --------
    >>> subsonic_laminar_flux(2.0, 0.0, 1.0)
    2.0
    """
    return 2.0 * N / (B + math.sqrt(B * B + 4.0 * A * N))


@jitable
def subsonic_turbulent_x(N: float, A: float, L_d: float, a: float, b: float) -> float:
    r"""Colebrook's :math:`x = 1/\sqrt f` of turbulent isothermal pipe flow, the outlet
    subsonic.

    The balance gives the flux from x, :math:`G = x\sqrt N/s` with
    :math:`s = \sqrt{L/d + A x^2}`, so Colebrook's equation in the pipe's own terms
    reads :math:`g(x) = x + C \ln(a + b s) = 0` with :math:`C = 2/\ln 10`,
    :math:`a = \epsilon/(3.7 d)` and :math:`b = 2.51 \mu/(d \sqrt N)`: the flow
    drops out (at a given pressure drop Colebrook is explicit but for the gas's
    acceleration, which enters through s).  Newton's method from the fixed point's
    first step, :math:`s` taken at :math:`x^2 = 50`; :math:`g'` is within a few
    per cent of 1 and :math:`g''` small, so Halley's method reaches round-off in one
    or two steps.

    Parameters
    ----------
    N : float
        :math:`(p_1^2 - p_2^2)/(R T)` [kg^2/(s^2 m^4)]
    A : float
        The acceleration term :math:`2 \ln(p_1/p_2)` [-]
    L_d : float
        Length over diameter [-]
    a : float
        Roughness over 3.7 diameters [-]
    b : float
        :math:`2.51 \mu / (d \sqrt N)` [-]

    Returns
    -------
    float
        x [-]

    Examples
    --------
    >>> x = subsonic_turbulent_x(1e6, 0.0, 100.0, 0.0, 1e-4)
    >>> abs(x + COLEBROOK_C * math.log(1e-3)) < 1e-12
    True
    """
    x = -COLEBROOK_C * math.log(a + b * math.sqrt(L_d + 50.0 * A))
    for _ in range(20):
        s = math.sqrt(L_d + A * x * x)
        y = a + b * s
        g = x + COLEBROOK_C * math.log(y)
        h = COLEBROOK_C * b * A / (s * y)
        dg = 1.0 + h * x
        ddg = h * (1.0 - A * x * x * (a + 2.0 * b * s) / (s * s * y))
        # Halley's step: the error falls with its cube
        step = g / dg / (1.0 - 0.5 * g * ddg / (dg * dg))
        x -= step
        if abs(step) < HALLEY_TOLERANCE * x:
            break
    return x


@jitable
def subsonic_blend_reynolds(M: float, A: float, L_d: float, a: float, lo: float, hi: float,
                            x: float) -> tuple[float, float]:
    r"""Reynolds number of isothermal pipe flow in the laminar-turbulent blend of
    :func:`friction_slope`, the outlet subsonic.

    The balance in terms of :math:`Re = G d/\mu` reads
    :math:`Re^2 (f L/d + A) = M`, :math:`M = N d^2/\mu^2`, with
    :math:`f = (1 - w) 64/Re + w/x^2` and Colebrook's
    :math:`x + C \ln(a + 2.51 x/Re) = 0` (:func:`colebrook`): Newton's method in
    (Re, x) together, Re kept in the bracket [lo, hi] that the laminar and the
    turbulent solutions give (the blend's friction factor lies between theirs).

    Parameters
    ----------
    M : float
        :math:`(p_1^2 - p_2^2) d^2/(R T \mu^2)` [-]
    A : float
        The acceleration term :math:`2 \ln(p_1/p_2)` [-]
    L_d : float
        Length over diameter [-]
    a : float
        Roughness over 3.7 diameters [-]
    lo, hi : float
        Reynolds numbers that bracket the solution [-]
    x : float
        Start for Colebrook's :math:`1/\sqrt f` [-]

    Returns
    -------
    tuple of float
        Re [-] (-1 when Newton's method has not converged) and the friction factor [-]

    Examples
    --------
    >>> M = 9e6 * (friction_factor(3000.0, 0.0) * 100.0 + 0.001)
    >>> Re, f = subsonic_blend_reynolds(M, 0.001, 100.0, 0.0, 2300.0, 4000.0, 6.0)
    >>> round(Re, 6), abs(f / friction_factor(Re, 0.0) - 1.0) < 1e-12
    (3000.0, True)
    """
    span = RE_TURBULENT - RE_LAMINAR
    v = 0.5 * (lo + hi)
    for _ in range(40):
        y = a + 2.51 * x / v
        r1 = x + COLEBROOK_C * math.log(y)
        s = (v - RE_LAMINAR) / span
        w = s * s * (3.0 - 2.0 * s)
        dw = 6.0 * s * (1.0 - s) / span
        lam = 64.0 / v
        tur = 1.0 / (x * x)
        f = (1.0 - w) * lam + w * tur
        r2 = v * v * (f * L_d + A) - M
        a11 = 2.0 * v * (f * L_d + A) + v * v * L_d * (-(1.0 - w) * lam / v + dw * (tur - lam))
        a12 = v * v * L_d * (-2.0 * w * tur / x)
        a21 = -COLEBROOK_C * 2.51 * x / (v * v * y)
        a22 = 1.0 + COLEBROOK_C * 2.51 / (v * y)
        det = a11 * a22 - a12 * a21
        dv = (r2 * a22 - r1 * a12) / det
        dx = (r1 * a11 - r2 * a21) / det
        new = v - dv
        # bisect when a step leaves the bracket
        v = new if lo < new < hi else 0.5 * (v + (lo if new <= lo else hi))
        x -= dx
        if abs(dv) < NEWTON_TOLERANCE * v and abs(dx) < NEWTON_TOLERANCE * x:
            # f at the converged Re and x, not at the iterate before
            s = (v - RE_LAMINAR) / span
            w = s * s * (3.0 - 2.0 * s)
            return v, (1.0 - w) * 64.0 / v + w / (x * x)
    return -1.0, 0.0


@jitable
def choked_turbulent(L_d: float, a: float, b: float, x: float) -> tuple[float, float]:
    r"""Colebrook's :math:`x = 1/\sqrt f` and the square z of the critical pressure
    ratio of turbulent isothermal pipe flow choked by friction.

    Choked, the flux is :math:`G = p_1/\sqrt{z R T}`, so the Reynolds number is
    :math:`Re = d p_1/(\mu\sqrt{z R T})`, and the two equations

    .. math:: z - 1 - \ln z = (L/d)/x^2, \qquad x + C\ln(a + b\,x\sqrt z) = 0

    (:func:`choking_z`; Colebrook with :math:`C = 2/\ln 10`,
    :math:`a = \epsilon/(3.7 d)`, :math:`b = 2.51 \mu\sqrt{R T}/(d p_1)`) are
    solved together by Newton's method in (x, z), from a given x (the subsonic
    solution's: the choked flow is larger, its x a little larger) and
    :func:`choking_z_start` at that x.

    Parameters
    ----------
    L_d : float
        Length over diameter [-]
    a : float
        Roughness over 3.7 diameters [-]
    b : float
        :math:`2.51 \mu \sqrt{R T} / (d p_1)` [-]
    x : float
        Start for x [-]

    Returns
    -------
    tuple of float
        x [-] and z [-]

    Examples
    --------
    >>> x, z = choked_turbulent(200.0, 0.0, 1e-5, 7.0)
    >>> abs(z - 1.0 - math.log(z) - 200.0 / x**2) < 1e-12
    True
    """
    z = choking_z_start(L_d / (x * x))
    for _ in range(40):
        rz = math.sqrt(z)
        y = a + b * x * rz
        f1 = z - 1.0 - math.log(z) - L_d / (x * x)
        f2 = x + COLEBROOK_C * math.log(y)
        j11 = 2.0 * L_d / (x * x * x)  # d f1 / dx
        j12 = 1.0 - 1.0 / z  # d f1 / dz
        j21 = 1.0 + COLEBROOK_C * b * rz / y
        j22 = COLEBROOK_C * b * x / (2.0 * rz * y)
        det = j11 * j22 - j12 * j21
        dx = (f1 * j22 - f2 * j12) / det
        dz = (f2 * j11 - f1 * j21) / det
        x -= dx
        # z stays above 1, where the left side of the choking equation is monotonic
        z = max(z - dz, 0.5 * (1.0 + z))
        if abs(dx) < NEWTON_TOLERANCE * x and abs(dz) < NEWTON_TOLERANCE * z:
            break
    return x, z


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
    closed form, :func:`subsonic_laminar_flux`), turbulent subsonic (Colebrook in
    the pipe's terms, :func:`subsonic_turbulent_x`), turbulent choked
    (:func:`choked_turbulent`); what none of them holds (the laminar-turbulent
    blend, a laminar choked flow) goes to :func:`isothermal_flux_by_iteration`.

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
    :func:`choking_z`.  The closed forms of :func:`isothermal_pipe_flow` do not
    reach the laminar-turbulent blend and laminar choked flows; this does.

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
