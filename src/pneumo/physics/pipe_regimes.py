r"""The isothermal pipe law of :mod:`pneumo.physics.pipeflow`, regime by regime.

The balance :math:`G^2 (K + A) = N` (:math:`N = (p_1^2 - p_2^2)/RT`,
:math:`A = 2\ln(p_1/p_2)`, :math:`K = f L/d`) grows with the flux in every regime,
so the solution of one regime's equations that falls inside that regime is the
solution: each function here solves one regime, in closed form or by a Newton or
Halley iteration of two or three steps from a start of the arguments alone, and
:func:`pneumo.physics.pipeflow.isothermal_pipe_flow` tries them in turn.  The
friction factor is laminar 64/Re up to :data:`RE_LAMINAR`, Colebrook-White from
:data:`RE_TURBULENT` and a smoothstep blend in between
(:func:`pneumo.physics.pipeflow.friction_slope`).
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
def choking_z_start(K: float) -> float:
    r"""An estimate, within 0.5 %, of the root z > 1 of :math:`z - 1 - \ln z = K`
    (:func:`pneumo.physics.pipeflow.choking_z`).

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
    >>> from pneumo.physics.pipeflow import choking_z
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
    :func:`pneumo.physics.pipeflow.friction_slope`, the outlet subsonic.

    The balance in terms of :math:`Re = G d/\mu` reads
    :math:`Re^2 (f L/d + A) = M`, :math:`M = N d^2/\mu^2`, with
    :math:`f = (1 - w) 64/Re + w/x^2` and Colebrook's
    :math:`x + C \ln(a + 2.51 x/Re) = 0` (:func:`pneumo.physics.pipeflow.colebrook`):
    Newton's method in (Re, x) together, Re kept in the bracket [lo, hi] that the laminar and the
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
    >>> from pneumo.physics.pipeflow import friction_factor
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

    (:func:`pneumo.physics.pipeflow.choking_z`; Colebrook with :math:`C = 2/\ln 10`,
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
