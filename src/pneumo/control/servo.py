"""Servo-pneumatic position control with a proportional valve: state feedback on
position, speed and pressure force, with friction and valve-overlap compensation.

The reference servo-pneumatic controllers of the literature close three loops on a
proportional directional valve: position, velocity and acceleration ("PVA", Ning
and Bone 2005) or, in place of the noisy acceleration, the pressure difference,
which is the acceleration's cause (``m a = F_p - F_fr - F_load``); they compensate
the friction with a feed-forward force and the spool overlap with a jump over the
dead band.  This one is written as a cascade so that each gain has a physical unit:

* position: ``v* = sign(e) min(kx |e|, sqrt(2 a_brake |e|))``, the speed wanted
  (linear near the target, the braking parabola far from it);
* speed: ``F* = kv (v* - v) + f_fric sat(e / e_fric) + I`` with ``dI/dt = ki e`` inside
  ``e_int`` (clamped to ``i_max``, frozen inside ``tol``): the force wanted;
* force: the spool command ``u = (F* - F_p - t_lead dF_p/dt) / (f_scale g(x)) + v* /
  v_free``,
  ``F_p = pA A_cap - pB A_ann - p0 A_rod`` (seed Eq. 5) from the measured pressures,
  the rate term a lead against the chamber's lag, ``g(x)`` the force rate of a command
  relative to mid-stroke (the chambers' ``A/V``: gain scheduling, which keeps the
  force loop's bandwidth from end stop to end stop), the last term the flow the
  wanted speed needs (feed-forward), and ``u_overlap sign(u)`` added to jump the spool's
  overlap; clipped to -1 to 1.

Inside ``tol`` at rest the piston is in position: the force loop holds the force it
stopped with (``F* = F_hold``, ``v* = 0``), against the valve's centre leakage, until
the error exceeds ``2 tol``.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo.control.interface import I, O, controller, slots

SERVO_P = slots("kx", "a_brake", "kv", "ki", "r_break", "e_int", "tol", "i_max", "f_fric",
                "e_fric", "f_max", "f_scale", "t_lead", "v_free", "u_overlap", "u_band", "tau",
                "v_stop", "A_cap",
                "A_ann", "A_rod", "p0", "stroke", "V_A0", "V_B0")
SERVO_S = slots("x_prev", "v", "init", "integral", "f_prev", "f_rate", "locked", "f_hold")


def _force_rate_gain(p: np.ndarray, x: float) -> float:
    """How fast an opening changes the pressure force at ``x`` [m], relative to
    mid-stroke [-]: ``g(x)/g(L/2)`` with ``g = A_cap/V_A + A_ann/V_B``.

    A flow ``q`` into a chamber of volume ``V`` raises its pressure at ``R T q / V``,
    so the force rate of one spool command scales with ``A/V`` of both chambers; the
    chambers' volumes are the dead volumes plus the swept ones (``V_A = V_A0 + A_cap
    x``).  Near an end stop the small chamber makes the force loop many times faster.
    """
    a_cap, a_ann, stroke = p[SERVO_P.A_cap], p[SERVO_P.A_ann], p[SERVO_P.stroke]
    v_a0, v_b0 = p[SERVO_P.V_A0], p[SERVO_P.V_B0]
    xc = min(stroke, max(0.0, x))
    # a chamber without dead volume is taken as 1 mm^3 at its end stop, not as empty
    g = (a_cap / max(1e-9, v_a0 + a_cap * xc)
         + a_ann / max(1e-9, v_b0 + a_ann * (stroke - xc)))
    half = 0.5 * stroke
    g_mid = a_cap / max(1e-9, v_a0 + a_cap * half) + a_ann / max(1e-9, v_b0 + a_ann * half)
    return g / g_mid


def _filtered_rate(s: np.ndarray, k_prev: int, k_rate: int, value: float, first: bool,
                   tau: float, dt: float) -> float:
    """First-order filtered difference of ``value`` over ``tau`` [s] (per second); the
    last value and the rate are the states at ``k_prev`` and ``k_rate``."""
    if first:
        s[k_prev] = value
        s[k_rate] = 0.0
        return 0.0
    s[k_rate] = s[k_rate] + dt / (tau + dt) * ((value - s[k_prev]) / dt - s[k_rate])
    s[k_prev] = value
    return s[k_rate]


@controller(
    SERVO_P, SERVO_S, setpoint="length", arrangement="proportional",
    defaults={"kx": 20.0, "a_brake": 6.672, "kv": 1181.0, "ki": 82790.0, "r_break": 13.45,
              "e_int": 2e-3,
              "tol": 1.294e-05, "i_max": 300.0, "f_fric": 62.56, "e_fric": 0.0001431,
              "f_max": 3000.0,
              "f_scale": 137.0, "t_lead": 3e-3, "v_free": 1.0, "u_overlap": 0.02473,
              "u_band": 0.001919,
              "tau": 3e-3, "v_stop": 0.01, "A_cap": None, "A_ann": None, "A_rod": None,
              "p0": None, "stroke": None, "V_A0": None, "V_B0": None},
    dimensions={"kx": "frequency", "a_brake": "acceleration", "kv": "viscous",
                "ki": "stiffness_rate", "r_break": "force_rate", "e_int": "length",
                "tol": "length", "i_max": "force",
                "f_fric": "force", "e_fric": "length", "f_max": "force", "f_scale": "force",
                "t_lead": "time",
                "v_free": "velocity", "u_overlap": "ratio", "u_band": "ratio", "tau": "time",
                "v_stop": "velocity", "A_cap": "area", "A_ann": "area", "A_rod": "area",
                "p0": "pressure", "stroke": "length", "V_A0": "volume", "V_B0": "volume"},
    positive=("kx", "a_brake", "f_scale", "v_free", "tau", "e_fric", "u_band"),
    description="servo position control, proportional valve: position, speed and "
                "pressure-force feedback with friction and overlap compensation")
def position_servo_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Position control with a 5/3 proportional valve: state feedback on position, speed
    and the pressure force, friction and overlap compensated (see the module).

    States: the last position and the speed estimate (a filtered difference over
    ``tau``), whether they are set, the integral force, the last pressure force and
    its filtered rate, the in-position lock and the force it holds.
    """
    dt = i[I.dt]
    tau = p[SERVO_P.tau]
    first = s[SERVO_S.init] == 0.0
    s[SERVO_S.init] = 1.0
    v = _filtered_rate(s, SERVO_S.x_prev, SERVO_S.v, i[I.x], first, tau, dt)
    f_p = i[I.pA] * p[SERVO_P.A_cap] - i[I.pB] * p[SERVO_P.A_ann] - p[SERVO_P.p0] * p[SERVO_P.A_rod]
    f_rate = _filtered_rate(s, SERVO_S.f_prev, SERVO_S.f_rate, f_p, first, tau, dt)
    e = i[I.setpoint] - i[I.x]
    ae = abs(e)
    tol = p[SERVO_P.tol]
    v_want = min(p[SERVO_P.kx] * ae, math.sqrt(2.0 * p[SERVO_P.a_brake] * ae))
    if e < 0.0:
        v_want = -v_want
    i_max = p[SERVO_P.i_max]
    if ae > p[SERVO_P.e_int]:
        # far from the target: no integral (no wind-up during the travel)
        s[SERVO_S.integral] = 0.0
    elif ae > tol:
        rate = p[SERVO_P.ki] * e
        if abs(v) < p[SERVO_P.v_stop]:
            # stuck short of the target: the force also ramps at r_break until the seals
            # break away (the integral of a small error alone takes seconds)
            rate = rate + (p[SERVO_P.r_break] if e > 0.0 else -p[SERVO_P.r_break])
        s[SERVO_S.integral] = min(i_max, max(-i_max, s[SERVO_S.integral] + rate * dt))
    # the friction fed forward, its sign taken smoothly over e_fric: a sign that flips
    # with the sensor noise at the target would rock the piston loose
    f_ff = 0.0
    if ae > tol:
        f_ff = p[SERVO_P.f_fric] * min(1.0, max(-1.0, e / p[SERVO_P.e_fric]))
    f_max = p[SERVO_P.f_max]
    f_target = min(f_max, max(-f_max, p[SERVO_P.kv] * (v_want - v) + f_ff
                              + s[SERVO_S.integral]))
    if s[SERVO_S.locked] == 0.0 and ae <= tol and abs(v) < p[SERVO_P.v_stop]:
        s[SERVO_S.locked] = 1.0
        s[SERVO_S.f_hold] = f_p
    elif ae > 2.0 * tol:
        s[SERVO_S.locked] = 0.0
    if s[SERVO_S.locked] != 0.0:
        # in position: hold the force the piston stopped with, so that the valve's centre
        # leakage does not drift the chambers until the seals break away
        f_target = s[SERVO_S.f_hold]
        v_want = 0.0
    gain = _force_rate_gain(p, i[I.x])
    f_scale = p[SERVO_P.f_scale] * gain
    u = (f_target - f_p - p[SERVO_P.t_lead] * f_rate) / f_scale + v_want / p[SERVO_P.v_free]
    # over the spool's overlap: a jump, taken over u_band so that noise about u = 0 does
    # not chatter the spool from one side of the overlap to the other
    u = u + p[SERVO_P.u_overlap] * min(1.0, max(-1.0, u / p[SERVO_P.u_band]))
    o[O.command_A] = min(1.0, max(-1.0, u))
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


#: the servo-pneumatic controllers, for the built-ins' table
SERVO_STEPS = (position_servo_step,)
