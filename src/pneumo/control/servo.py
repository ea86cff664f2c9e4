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

Speed and force control with the same valve (``speed_servo``, ``force_servo``):
both close an inner loop on the pneumatic force of the measured chamber
pressures, ``F_p = pA A_cap - pB A_ann - p0 A_rod`` (seed Eq. 5), and turn a force
error into a spool command ``u`` from -1 to 1:

.. math::

    u = \\frac{w}{f_{scale}\\, g(x)} + u_{ff}
        + u_{overlap} \\, \\mathrm{clip}(w / f_{band}, -1, 1),
    \\qquad w = F^* - F_p - t_{lead} \\dot F_p

``g(x)`` is the force rate of one command relative to mid-stroke (the chambers'
``A/V``: a flow ``q`` into a volume ``V`` raises its pressure at ``R T q / V``), so the
loop keeps its bandwidth from one end stop to the other; the rate term ``t_lead dF_p/dt``
is a lead against the chambers' lag; ``u_ff`` is the spool opening the flow of the set
motion needs (feed-forward); the last term jumps the spool's overlap smoothly (full
jump once the force error exceeds ``f_band``, proportionally less inside it, so that the
sensor noise does not pump air through the ports).  The command is clipped to -1 to 1.

* :func:`speed_servo_step`: the set speed through a ramp of ``a_ref`` (``v_ref``), the
  force wanted ``F* = m_ff a_ref + f_fric sign(v_set) + b_visc v_ref + kv (v_ref - v) +
  I`` (``dI/dt = ki (v_ref - v)``, held while the spool is saturated), and ``u_ff =
  v_ref / v_free``;
* :func:`force_servo_step`: ``F* = F_set + I`` with ``dI/dt = ki (F_set - F_p)``
  (clamped to ``i_max``) and no feed-forward (the piston is pressed on its load and
  hardly moves).

Every step is written in the exportable subset (docs/control.md): the C and Structured
Text exporters translate them line by line; the filtered rate, the chamber gain and
the pressure force are the shared blocks of :mod:`pneumo.control.blocks`.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo.control.blocks import chamber_gain, filtered_rate, pressure_force
from pneumo.control.interface import PLANT_PARAMS, I, O, controller, slots

#: the plant's figures (areas, ambient pressure, stroke, dead volumes), which the
#: cylinder supplies
_PLANT = dict.fromkeys(PLANT_PARAMS)

SERVO_P = slots("kx", "a_brake", "kv", "ki", "r_break", "e_int", "tol", "i_max", "f_fric",
                "e_fric", "f_max", "f_scale", "t_lead", "v_free", "u_overlap", "u_band", "tau",
                "v_stop", "A_cap",
                "A_ann", "A_rod", "p0", "stroke", "V_A0", "V_B0")
SERVO_S = slots("x_prev", "v", "init", "integral", "f_prev", "f_rate", "locked", "f_hold")


def _spool_command(w: float, scale: float, u_ff: float, u_overlap: float,
                   f_band: float) -> float:
    """The spool command [-] for the led force error ``w`` [N]: ``w / scale + u_ff``
    plus the overlap jump ``u_overlap clip(w / f_band)``, clipped to -1 to 1."""
    jump = u_overlap * min(1.0, max(-1.0, w / f_band))
    return min(1.0, max(-1.0, w / scale + u_ff + jump))


@controller(
    SERVO_P, SERVO_S, setpoint="length", arrangement="proportional",
    defaults={"kx": 20.0, "a_brake": 6.672, "kv": 1181.0, "ki": 82790.0, "r_break": 13.45,
              "e_int": 2e-3,
              "tol": 1.294e-05, "i_max": 300.0, "f_fric": 62.56, "e_fric": 0.0001431,
              "f_max": 3000.0,
              "f_scale": 137.0, "t_lead": 3e-3, "v_free": 1.0, "u_overlap": 0.02473,
              "u_band": 0.001919,
              "tau": 3e-3, "v_stop": 0.01, **_PLANT},
    dimensions={"kx": "frequency", "a_brake": "acceleration", "kv": "viscous",
                "ki": "stiffness_rate", "r_break": "force_rate", "e_int": "length",
                "tol": "length", "i_max": "force",
                "f_fric": "force", "e_fric": "length", "f_max": "force", "f_scale": "force",
                "t_lead": "time",
                "v_free": "velocity", "u_overlap": "ratio", "u_band": "ratio", "tau": "time",
                "v_stop": "velocity", **PLANT_PARAMS},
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
    v = filtered_rate(s, SERVO_S.x_prev, SERVO_S.v, i[I.x], first, tau, dt)
    f_p = pressure_force(i[I.pA], i[I.pB], p[SERVO_P.A_cap], p[SERVO_P.A_ann], p[SERVO_P.p0],
                         p[SERVO_P.A_rod])
    f_rate = filtered_rate(s, SERVO_S.f_prev, SERVO_S.f_rate, f_p, first, tau, dt)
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
    gain = chamber_gain(i[I.x], p[SERVO_P.A_cap], p[SERVO_P.A_ann], p[SERVO_P.stroke],
                         p[SERVO_P.V_A0], p[SERVO_P.V_B0])
    f_scale = p[SERVO_P.f_scale] * gain
    u = (f_target - f_p - p[SERVO_P.t_lead] * f_rate) / f_scale + v_want / p[SERVO_P.v_free]
    # over the spool's overlap: a jump, taken over u_band so that noise about u = 0 does
    # not chatter the spool from one side of the overlap to the other
    u = u + p[SERVO_P.u_overlap] * min(1.0, max(-1.0, u / p[SERVO_P.u_band]))
    o[O.command_A] = min(1.0, max(-1.0, u))
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


SPEED_SERVO_P = slots("kv", "ki", "i_max", "f_fric", "b_visc", "m_ff", "a_ref", "f_scale",
                      "t_lead", "v_free", "u_overlap", "f_band", "tau", "A_cap", "A_ann",
                      "A_rod", "p0", "stroke", "V_A0", "V_B0")
SPEED_SERVO_S = slots("x_prev", "v", "init", "f_prev", "f_rate", "integral", "v_ref",
                      "saturated")


@controller(
    SPEED_SERVO_P, SPEED_SERVO_S, setpoint="velocity", arrangement="proportional",
    defaults={"kv": 350.0, "ki": 5e3, "i_max": 500.0, "f_fric": 40.0, "b_visc": 100.0,
              "m_ff": 15.0, "a_ref": 14.0, "f_scale": 550.0, "t_lead": 1e-3, "v_free": 1.5,
              "u_overlap": 0.02, "f_band": 20.0, "tau": 1e-3, **_PLANT},
    dimensions={"kv": "viscous",  # F* = kv (v_ref - v) [N s/m]
                "ki": "stiffness",  # dI/dt = ki (v_ref - v) [N/m]
                "i_max": "force", "f_fric": "force", "b_visc": "viscous", "m_ff": "mass",
                "a_ref": "acceleration", "f_scale": "force", "t_lead": "time",
                "v_free": "velocity", "u_overlap": "ratio", "f_band": "force",
                "tau": "time", **PLANT_PARAMS},
    positive=("a_ref", "f_scale", "v_free", "f_band", "tau"),
    description="speed control with a proportional valve: PI on speed with acceleration "
                "and flow feed-forward, pressure-force inner loop")
def speed_servo_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Speed control with a 5/3 proportional valve (see the module for the equations).

    The set speed passes a ramp of ``a_ref`` [m/s^2]; the force wanted feeds forward the
    ramp's acceleration times ``m_ff`` [kg], the Coulomb and viscous friction, and adds
    a PI on the speed error; the spool command meters that force through the pressure
    force loop and opens ``v_ref / v_free`` for the flow the speed needs.  A set speed
    of 0 centres the spool; once the limit switch the piston moves towards closes, the
    spool is held open towards it.  States: the position and speed estimate, the
    pressure force and its rate, the integral, the ramped set speed, whether the
    spool was saturated.
    """
    dt = i[I.dt]
    tau = p[SPEED_SERVO_P.tau]
    first = s[SPEED_SERVO_S.init] == 0.0
    s[SPEED_SERVO_S.init] = 1.0
    v = filtered_rate(s, SPEED_SERVO_S.x_prev, SPEED_SERVO_S.v, i[I.x], first, tau, dt)
    f_p = pressure_force(i[I.pA], i[I.pB], p[SPEED_SERVO_P.A_cap], p[SPEED_SERVO_P.A_ann],
                         p[SPEED_SERVO_P.p0], p[SPEED_SERVO_P.A_rod])
    f_rate = filtered_rate(s, SPEED_SERVO_S.f_prev, SPEED_SERVO_S.f_rate, f_p, first, tau, dt)
    v_set = i[I.setpoint]
    # the set speed through a ramp of a_ref: a_now is the ramp's acceleration this scan
    step = p[SPEED_SERVO_P.a_ref] * dt
    dv = min(step, max(-step, v_set - s[SPEED_SERVO_S.v_ref]))
    s[SPEED_SERVO_S.v_ref] = s[SPEED_SERVO_S.v_ref] + dv
    v_ref = s[SPEED_SERVO_S.v_ref]
    a_now = dv / dt
    err = v_ref - v
    i_max = p[SPEED_SERVO_P.i_max]
    if s[SPEED_SERVO_S.saturated] == 0.0 and v_set != 0.0 and dv == 0.0:
        # once the ramp is done and while the spool is not saturated (no wind-up)
        s[SPEED_SERVO_S.integral] = min(i_max, max(-i_max, s[SPEED_SERVO_S.integral]
                                                   + p[SPEED_SERVO_P.ki] * err * dt))
    f_ff = 0.0
    if v_set > 0.0:
        f_ff = p[SPEED_SERVO_P.f_fric]
    elif v_set < 0.0:
        f_ff = -p[SPEED_SERVO_P.f_fric]
    f_target = (p[SPEED_SERVO_P.m_ff] * a_now + f_ff + p[SPEED_SERVO_P.b_visc] * v_ref
                + p[SPEED_SERVO_P.kv] * err + s[SPEED_SERVO_S.integral])
    gain = chamber_gain(i[I.x], p[SPEED_SERVO_P.A_cap], p[SPEED_SERVO_P.A_ann],
                         p[SPEED_SERVO_P.stroke], p[SPEED_SERVO_P.V_A0], p[SPEED_SERVO_P.V_B0])
    w = f_target - f_p - p[SPEED_SERVO_P.t_lead] * f_rate
    # the flow the set speed needs: A_cap v extending, A_ann v retracting
    u_ff = v_ref / p[SPEED_SERVO_P.v_free]
    if v_ref < 0.0:
        u_ff = u_ff * p[SPEED_SERVO_P.A_cap] / p[SPEED_SERVO_P.A_ann]
    u = _spool_command(w, p[SPEED_SERVO_P.f_scale] * gain, u_ff,
                       p[SPEED_SERVO_P.u_overlap], p[SPEED_SERVO_P.f_band])
    s[SPEED_SERVO_S.saturated] = 1.0 if abs(u) >= 1.0 else 0.0
    if v_set == 0.0:
        u = 0.0
    elif (v_set > 0.0 and i[I.limit_extended] > 0.5) or (
            v_set < 0.0 and i[I.limit_retracted] > 0.5):
        # the stroke is done: hold the spool open towards the end stop
        u = 1.0 if v_set > 0.0 else -1.0
    o[O.command_A] = u
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


FORCE_SERVO_P = slots("ki", "i_max", "f_scale", "t_lead", "u_overlap", "f_band", "tau",
                      "A_cap", "A_ann", "A_rod", "p0", "stroke", "V_A0", "V_B0")
FORCE_SERVO_S = slots("f_prev", "f_rate", "init", "integral")


@controller(
    FORCE_SERVO_P, FORCE_SERVO_S, setpoint="force", arrangement="proportional",
    defaults={"ki": 50.0, "i_max": 300.0, "f_scale": 150.0, "t_lead": 2e-3,
              "u_overlap": 0.02, "f_band": 3.0, "tau": 3e-3, **_PLANT},
    dimensions={"ki": "frequency",  # dI/dt = ki (F_set - F_p) [1/s]
                "i_max": "force", "f_scale": "force", "t_lead": "time", "u_overlap": "ratio",
                "f_band": "force", "tau": "time", **PLANT_PARAMS},
    positive=("f_scale", "f_band", "tau"),
    description="force control with a proportional valve: PI on the pressure force with "
                "a rate lead and overlap compensation")
def force_servo_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Force control with a 5/3 proportional valve: a PI on the measured pressure force.

    ``F* = F_set + I``, ``dI/dt = ki (F_set - F_p)`` clamped to ``i_max``; the spool
    command is ``(F* - F_p - t_lead dF_p/dt) / (f_scale g(x))`` with the overlap jump
    (see the module).  Extending (``u > 0``) charges chamber A and exhausts B, so both
    chambers work on the force.  States: the last pressure force, its filtered rate,
    whether they are set, the integral.
    """
    dt = i[I.dt]
    first = s[FORCE_SERVO_S.init] == 0.0
    s[FORCE_SERVO_S.init] = 1.0
    f_p = pressure_force(i[I.pA], i[I.pB], p[FORCE_SERVO_P.A_cap], p[FORCE_SERVO_P.A_ann],
                         p[FORCE_SERVO_P.p0], p[FORCE_SERVO_P.A_rod])
    f_rate = filtered_rate(s, FORCE_SERVO_S.f_prev, FORCE_SERVO_S.f_rate, f_p, first,
                   p[FORCE_SERVO_P.tau], dt)
    err = i[I.setpoint] - f_p
    i_max = p[FORCE_SERVO_P.i_max]
    s[FORCE_SERVO_S.integral] = min(i_max, max(-i_max, s[FORCE_SERVO_S.integral]
                                               + p[FORCE_SERVO_P.ki] * err * dt))
    gain = chamber_gain(i[I.x], p[FORCE_SERVO_P.A_cap], p[FORCE_SERVO_P.A_ann],
                         p[FORCE_SERVO_P.stroke], p[FORCE_SERVO_P.V_A0], p[FORCE_SERVO_P.V_B0])
    w = err + s[FORCE_SERVO_S.integral] - p[FORCE_SERVO_P.t_lead] * f_rate
    o[O.command_A] = _spool_command(w, p[FORCE_SERVO_P.f_scale] * gain, 0.0,
                                    p[FORCE_SERVO_P.u_overlap], p[FORCE_SERVO_P.f_band])
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


#: the servo-pneumatic controllers, for the built-ins' table
SERVO_STEPS = (position_servo_step, speed_servo_step, force_servo_step)
