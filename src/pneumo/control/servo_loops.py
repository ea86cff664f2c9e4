"""Speed and force control with a 5/3 proportional valve: the spool meters the flow.

Both controllers close an inner loop on the pneumatic force of the measured chamber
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

Both are written in the exportable subset (docs/control.md: the step's subset): the C and
Structured Text exporters translate them line by line.
"""

from __future__ import annotations

import numpy as np

from pneumo.control.interface import I, O, controller, slots

#: the plant's figures, which the cylinder supplies
_PLANT = {"A_cap": None, "A_ann": None, "A_rod": None, "p0": None, "stroke": None,
          "V_A0": None, "V_B0": None}
_PLANT_DIMENSIONS = {"A_cap": "area", "A_ann": "area", "A_rod": "area", "p0": "pressure",
                     "stroke": "length", "V_A0": "volume", "V_B0": "volume"}


def _chamber_gain(x: float, a_cap: float, a_ann: float, stroke: float, v_a0: float,
                  v_b0: float) -> float:
    """The force rate of a spool command at ``x`` [m] relative to mid-stroke [-].

    ``g = (A_cap/V_A + A_ann/V_B) / (A_cap/V_A + A_ann/V_B)|_{x = L/2}`` with the
    chambers' volumes ``V_A = V_A0 + A_cap x``, ``V_B = V_B0 + A_ann (L - x)`` [m^3].
    """
    xc = min(stroke, max(0.0, x))
    half = 0.5 * stroke
    g = a_cap / (v_a0 + a_cap * xc + 1e-12) + a_ann / (v_b0 + a_ann * (stroke - xc) + 1e-12)
    g_mid = a_cap / (v_a0 + a_cap * half + 1e-12) + a_ann / (v_b0 + a_ann * half + 1e-12)
    return g / g_mid


def _rate(s: np.ndarray, k_prev: int, k_rate: int, value: float, first: bool, tau: float,
          dt: float) -> float:
    """First-order filtered difference of ``value`` over ``tau`` [s], per second; the
    last value and the rate are the states at the slots ``k_prev`` and ``k_rate``."""
    if first:
        s[k_prev] = value
        s[k_rate] = 0.0
        return 0.0
    s[k_rate] = s[k_rate] + dt / (tau + dt) * ((value - s[k_prev]) / dt - s[k_rate])
    s[k_prev] = value
    return s[k_rate]


def _spool_command(w: float, scale: float, u_ff: float, u_overlap: float,
                   f_band: float) -> float:
    """The spool command [-] for the led force error ``w`` [N]: ``w / scale + u_ff``
    plus the overlap jump ``u_overlap clip(w / f_band)``, clipped to -1 to 1."""
    jump = u_overlap * min(1.0, max(-1.0, w / f_band))
    return min(1.0, max(-1.0, w / scale + u_ff + jump))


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
                "tau": "time", **_PLANT_DIMENSIONS},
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
    v = _rate(s, SPEED_SERVO_S.x_prev, SPEED_SERVO_S.v, i[I.x], first, tau, dt)
    f_p = (i[I.pA] * p[SPEED_SERVO_P.A_cap] - i[I.pB] * p[SPEED_SERVO_P.A_ann]
           - p[SPEED_SERVO_P.p0] * p[SPEED_SERVO_P.A_rod])
    f_rate = _rate(s, SPEED_SERVO_S.f_prev, SPEED_SERVO_S.f_rate, f_p, first, tau, dt)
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
    gain = _chamber_gain(i[I.x], p[SPEED_SERVO_P.A_cap], p[SPEED_SERVO_P.A_ann],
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
                "f_band": "force", "tau": "time", **_PLANT_DIMENSIONS},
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
    f_p = (i[I.pA] * p[FORCE_SERVO_P.A_cap] - i[I.pB] * p[FORCE_SERVO_P.A_ann]
           - p[FORCE_SERVO_P.p0] * p[FORCE_SERVO_P.A_rod])
    f_rate = _rate(s, FORCE_SERVO_S.f_prev, FORCE_SERVO_S.f_rate, f_p, first,
                   p[FORCE_SERVO_P.tau], dt)
    err = i[I.setpoint] - f_p
    i_max = p[FORCE_SERVO_P.i_max]
    s[FORCE_SERVO_S.integral] = min(i_max, max(-i_max, s[FORCE_SERVO_S.integral]
                                               + p[FORCE_SERVO_P.ki] * err * dt))
    gain = _chamber_gain(i[I.x], p[FORCE_SERVO_P.A_cap], p[FORCE_SERVO_P.A_ann],
                         p[FORCE_SERVO_P.stroke], p[FORCE_SERVO_P.V_A0], p[FORCE_SERVO_P.V_B0])
    w = err + s[FORCE_SERVO_S.integral] - p[FORCE_SERVO_P.t_lead] * f_rate
    o[O.command_A] = _spool_command(w, p[FORCE_SERVO_P.f_scale] * gain, 0.0,
                                    p[FORCE_SERVO_P.u_overlap], p[FORCE_SERVO_P.f_band])
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


#: the speed and force loops with a proportional valve, for the built-ins' table
SERVO_LOOP_STEPS = (speed_servo_step, force_servo_step)
