"""The spool of a proportional directional valve: its second-order response to the command
and the opening characteristic of its metering edges (docs/physics.md, section 6.2)."""

from __future__ import annotations

import math

from pneumo._jit import jitable


@jitable
def command_of_opening(o: float) -> float:
    r"""Spool command from a command channel's input opening [-].

    The channel carries the command the way a 0-10 V analogue input does, scaled to
    0..1: :math:`u = 2 o - 1 = U/5\,\mathrm{V} - 1`, clipped to :math:`-1 \le u \le 1`
    (5 V is the centre, 10 V the spool fully at P-A, 0 V fully at P-B).

    Parameters
    ----------
    o : float
        Input opening of the command channel, 0 to 1 (the voltage over 10 V) [-]

    Returns
    -------
    float
        Command, -1 to 1 [-]

    Examples
    --------
    >>> command_of_opening(0.75)
    0.5
    """
    return min(1.0, max(-1.0, 2.0 * o - 1.0))


@jitable
def spool_acceleration(s: float, v: float, u: float, omega: float, zeta: float) -> float:
    r"""Acceleration of the normalised spool position [1/s^2].

    The spool with its position controller (the electronics of e.g. Festo's MPYE or
    any proportional valve with spool feedback) follows the command as the
    second-order system a datasheet's frequency response describes (natural
    frequency :math:`\omega_n`, damping ratio :math:`\zeta`): the usual reduced
    model of a servo spool in the servo-pneumatics literature (e.g. Beater,
    *Pneumatic Drives*, Springer 2007; Richer and Hurmuzlu, J. Dyn. Sys. Meas.
    Control 122 (2000), who model the spool as a mass-spring-damper driven by the
    solenoid force); docs/physics.md section 6.2:

    .. math::

        \ddot s = \omega_n^2 (u - s) - 2 \zeta \omega_n \dot s

    Parameters
    ----------
    s : float
        Spool position, -1 (fully P-B) to 1 (fully P-A) [-]
    v : float
        Spool velocity [1/s]
    u : float
        Command, -1 to 1 [-]
    omega : float
        Natural frequency [rad/s]
    zeta : float
        Damping ratio [-]

    Returns
    -------
    float
        :math:`\ddot s` [1/s^2]

    Examples
    --------
    >>> spool_acceleration(0.0, 0.0, 1.0, 10.0, 0.7)
    100.0
    """
    return omega * omega * (u - s) - 2.0 * zeta * omega * v


@jitable
def spool_opening(s: float, side: float, overlap: float, leak: float) -> float:
    r"""Opening of one metering edge of a proportional spool [-].

    A path on side :math:`\sigma` (+1 for P-A and B-R, -1 for P-B and A-R) sees the
    travel :math:`\xi = \sigma s`.  With the overlap :math:`e` (a fraction of the
    travel; negative for underlap) and the leakage opening :math:`\lambda` of a closed
    edge, the opening grows linearly from the edge to full opening at the end of the
    travel:

    .. math::

        o(s) = \lambda + (1 - \lambda) \min\left(1, \max\left(0,
        \frac{\xi - e}{1 - e}\right)\right)

    So the centre (:math:`s = 0`) leaves :math:`\lambda` open with overlap and
    :math:`\lambda + (1 - \lambda)\,(-e)/(1 - e)` with underlap.

    Parameters
    ----------
    s : float
        Spool position, -1 to 1 [-]
    side : float
        +1: the path opens for s > 0; -1: for s < 0 [-]
    overlap : float
        Overlap as a fraction of the travel, -1 < e < 1 (negative: underlap) [-]
    leak : float
        Leakage opening of a closed edge, 0 to 1 [-]

    Returns
    -------
    float
        Opening, 0 to 1 [-]

    Examples
    --------
    >>> spool_opening(0.5, 1.0, 0.0, 0.0)
    0.5
    >>> spool_opening(0.0, 1.0, 0.1, 0.01)  # centred, overlapped: the leakage
    0.01
    """
    travel = (side * s - overlap) / (1.0 - overlap)
    return leak + (1.0 - leak) * min(1.0, max(0.0, travel))


def step_response(t: float, omega: float, zeta: float) -> float:
    r"""Unit step response of :math:`\ddot s = \omega_n^2 (1 - s) - 2\zeta\omega_n\dot s`
    from rest at 0, for an underdamped spool (:math:`0 < \zeta < 1`) [-].

    .. math::

        s(t) = 1 - \frac{e^{-\zeta\omega_n t}}{\sqrt{1-\zeta^2}}
        \sin\left(\omega_d t + \arccos\zeta\right), \quad
        \omega_d = \omega_n\sqrt{1-\zeta^2}

    (Ogata, *Modern Control Engineering*, 5th ed., sec. 5-3): overshoot
    :math:`e^{-\zeta\pi/\sqrt{1-\zeta^2}}` at the peak time :math:`\pi/\omega_d`.

    Parameters
    ----------
    t : float
        Time since the step [s]
    omega : float
        Natural frequency [rad/s]
    zeta : float
        Damping ratio, 0 < zeta < 1 [-]

    Returns
    -------
    float
        Spool position [-]

    Examples
    --------
    >>> abs(step_response(0.0, 100.0, 0.5)) < 1e-15
    True
    """
    root = math.sqrt(1.0 - zeta * zeta)
    return 1.0 - math.exp(-zeta * omega * t) / root * math.sin(omega * root * t
                                                                + math.acos(zeta))


@jitable
def spool_opening_slope(s: float, side: float, overlap: float, leak: float) -> float:
    r"""Derivative of :func:`spool_opening` by the spool position:
    :math:`\sigma (1 - \lambda)/(1 - e)` while the edge meters, 0 closed or fully open [-].

    Parameters
    ----------
    s : float
        Spool position, -1 to 1 [-]
    side : float
        +1 or -1, the side the path opens on [-]
    overlap : float
        Overlap as a fraction of the travel [-]
    leak : float
        Leakage opening of a closed edge [-]

    Returns
    -------
    float
        do/ds [-]

    Examples
    --------
    >>> spool_opening_slope(0.5, -1.0, 0.0, 0.0)
    0.0
    >>> spool_opening_slope(0.5, 1.0, 0.0, 0.0)
    1.0
    """
    travel = (side * s - overlap) / (1.0 - overlap)
    if travel <= 0.0 or travel >= 1.0:
        return 0.0
    return side * (1.0 - leak) / (1.0 - overlap)
