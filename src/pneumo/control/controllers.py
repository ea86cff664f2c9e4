"""The built-in controllers: each a step function over named slots (see ``interface``).

They are written exactly as a controller of one's own is (docs/control.md): module-level
slot tuples for the parameters (``*_P``) and states (``*_S``), the step declared with
:func:`~pneumo.control.interface.controller`.  Speeds are estimated from the measured
position by a first-order filtered difference, as a PLC would.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo.control.blocks import pressure_force, speed_estimate
from pneumo.control.interface import (
    PLANT_PARAMS,
    ControllerSpec,
    I,
    O,
    controller,
    slots,
    spec_of,
)
from pneumo.control.regulated import REGULATED_STEPS
from pneumo.control.servo import SERVO_STEPS

#: the plant's figures, which the cylinder supplies unless a gain overrides them
_PLANT_NAMES = ("A_cap", "A_ann", "A_rod", "p0")
_PLANT = dict.fromkeys(_PLANT_NAMES)
_PLANT_DIMENSIONS = {name: PLANT_PARAMS[name] for name in _PLANT_NAMES}
#: the cylinder's stroke and dead volumes, for the controllers that schedule on them
_GEOMETRY_NAMES = ("stroke", "V_A0", "V_B0")
_GEOMETRY = dict.fromkeys(_GEOMETRY_NAMES)
_GEOMETRY_DIMENSIONS = {name: PLANT_PARAMS[name] for name in _GEOMETRY_NAMES}

SEQ_P = slots("dwell", "cycles")
#: phase: 0 extending, 1 dwell out, 2 retracting, 3 dwell in, 4 done
SEQ_S = slots("phase", "t_phase", "count")


@controller(SEQ_P, SEQ_S, setpoint="none", defaults={"dwell": 0.2, "cycles": 3.0},
            dimensions={"dwell": "time", "cycles": "count"}, positive=("cycles",),
            description="end-to-end strokes on the limit switches, dwell, N cycles")
def sequencer_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """End-to-end strokes on the limit switches, a dwell at each end, ``cycles`` cycles.

    States: phase (0 extending, 1 dwell out, 2 retracting, 3 dwell in, 4 done), the
    time the phase began, cycles completed.
    """
    dwell = p[SEQ_P.dwell]
    cycles = p[SEQ_P.cycles]
    t = i[I.t]
    if s[SEQ_S.phase] == 0.0 and i[I.limit_extended] > 0.5:
        s[SEQ_S.phase] = 1.0
        s[SEQ_S.t_phase] = t
    elif s[SEQ_S.phase] == 1.0 and t - s[SEQ_S.t_phase] >= dwell:
        s[SEQ_S.phase] = 2.0
        s[SEQ_S.t_phase] = t
    elif s[SEQ_S.phase] == 2.0 and i[I.limit_retracted] > 0.5:
        s[SEQ_S.phase] = 3.0
        s[SEQ_S.t_phase] = t
    elif s[SEQ_S.phase] == 3.0 and t - s[SEQ_S.t_phase] >= dwell:
        s[SEQ_S.count] = s[SEQ_S.count] + 1.0
        s[SEQ_S.t_phase] = t
        s[SEQ_S.phase] = 0.0 if s[SEQ_S.count] < cycles else 4.0
    o[O.command_A] = 1.0 if s[SEQ_S.phase] <= 1.0 else -1.0
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


SPEED_P = slots("kv", "ki", "tau", "f_fric", "i_max", "f_band", "t_lag", "f_scale",
                    "b_visc", "v_free", "a_ref", "A_cap", "A_ann", "A_rod", "p0")
SPEED_S = slots("x_prev", "v", "init", "integral", "f_prev", "f_init", "f_rate",
                    "pulse_sum", "saturated", "v_ref")


@controller(
    SPEED_P, SPEED_S, setpoint="velocity",
    defaults={"kv": 1000.0, "ki": 2e4, "tau": 5e-3, "f_fric": 40.0, "i_max": 500.0,
              "f_band": 10.0, "t_lag": 7e-3, "f_scale": 400.0, "b_visc": 100.0,
              "v_free": 1.5, "a_ref": 15.0, **_PLANT},
    dimensions={"kv": "viscous",  # F* = kv (v_ref - v) [N s/m]
                "ki": "stiffness",  # dI/dt = ki (v_set - v) [N/m]
                "tau": "time", "f_fric": "force", "i_max": "force", "f_band": "force",
                "t_lag": "time", "f_scale": "force", "b_visc": "viscous",
                "v_free": "velocity", "a_ref": "acceleration", **_PLANT_DIMENSIONS},
    positive=("tau", "f_scale", "v_free", "a_ref"),
    description="speed control by pulses of a closed-centre valve, force inner loop")
def speed_pwm_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Speed control with a closed-centre valve by pulses: a PI on speed asks for a
    force, a bang-bang loop on the measured pressure force makes the pulses.

    The set speed passes a ramp of ``a_ref`` [m/s^2] (``v_ref``), then
    ``F* = f_fric + b_visc v_ref + kv (v_ref - v) + I`` with ``dI/dt = ki (v_set -
    v)`` while the force loop is not saturated (clamped to ``i_max``), the Coulomb and
    viscous friction fed forward.  Every scan the valve goes
    towards the sign of ``F* - F`` (extend, or retract so that it also brakes), where
    ``F = pA A_cap - pB A_ann - p0 A_rod + t_lag dF/dt`` is the measured pressure
    force led by the valve's lag; it holds when ``|F* - F| < f_band``.  The result
    is a pulse train whose width the loop modulates scan by scan (1 ms steps); the
    period-based PWM of the loop (``pwm_period`` >= 12 ms for this valve) was too
    slow for the force loop.  A set-point of 0 holds the valve closed; once the limit
    switch at the end of the stroke closes, the valve is held open towards it.
    """
    kv, ki, tau, f_fric, i_max, f_band, t_lag, f_scale, b_visc, v_free, a_ref = (
        p[SPEED_P.kv], p[SPEED_P.ki], p[SPEED_P.tau], p[SPEED_P.f_fric], p[SPEED_P.i_max],
        p[SPEED_P.f_band], p[SPEED_P.t_lag], p[SPEED_P.f_scale], p[SPEED_P.b_visc],
        p[SPEED_P.v_free], p[SPEED_P.a_ref])
    A_cap, A_ann, A_rod, p0 = (p[SPEED_P.A_cap], p[SPEED_P.A_ann], p[SPEED_P.A_rod],
                               p[SPEED_P.p0])
    v = speed_estimate(tau, s, SPEED_S.x_prev, SPEED_S.v, SPEED_S.init, i[I.x], i[I.dt])
    # the set speed through a ramp of a_ref (a reference prefilter: no overshoot)
    step = a_ref * i[I.dt]
    s[SPEED_S.v_ref] = s[SPEED_S.v_ref] + min(step, max(-step,
                                                       i[I.setpoint] - s[SPEED_S.v_ref]))
    v_ref = s[SPEED_S.v_ref]
    err = v_ref - v
    if s[SPEED_S.saturated] < 0.5 and v * v_ref > 0.25 * v_ref * v_ref:
        # integrate once moving and while the force loop is not saturated (no wind-up)
        s[SPEED_S.integral] = min(i_max, max(-i_max,
                                             s[SPEED_S.integral] + ki * err * i[I.dt]))
    f_ff = f_fric if i[I.setpoint] > 0.0 else -f_fric
    f_target = f_ff + b_visc * v_ref + kv * err + s[SPEED_S.integral]
    f_p = pressure_force(i[I.pA], i[I.pB], A_cap, A_ann, p0, A_rod)
    if s[SPEED_S.f_init] == 0.0:
        s[SPEED_S.f_init] = 1.0
        s[SPEED_S.f_prev] = f_p
    s[SPEED_S.f_rate] = s[SPEED_S.f_rate] + i[I.dt] / (tau + i[I.dt]) * (
        (f_p - s[SPEED_S.f_prev]) / i[I.dt] - s[SPEED_S.f_rate])
    s[SPEED_S.f_prev] = f_p
    df = f_target - (f_p + t_lag * s[SPEED_S.f_rate])
    o[O.command_A] = 0.0
    if abs(df) < f_band:
        df = 0.0
    at_end = (i[I.setpoint] > 0.0 and i[I.limit_extended] > 0.5) or (
        i[I.setpoint] < 0.0 and i[I.limit_retracted] > 0.5)
    # signed duty: the flow the set speed needs, plus the force correction
    u = v_ref / v_free + df / f_scale
    s[SPEED_S.saturated] = 1.0 if abs(u) > 1.0 else 0.0
    if at_end:  # the stroke is done: hold the valve open towards the end stop
        o[O.command_A] = 1.0 if i[I.setpoint] > 0.0 else -1.0
    elif i[I.setpoint] != 0.0:
        # pulse-density modulation: a one-scan pulse whenever the accumulated duty
        # reaches one (duty 1: the valve held open)
        s[SPEED_S.pulse_sum] = s[SPEED_S.pulse_sum] + min(1.0, abs(u))
        if s[SPEED_S.pulse_sum] >= 1.0:
            s[SPEED_S.pulse_sum] = s[SPEED_S.pulse_sum] - 1.0
            o[O.command_A] = 1.0 if u > 0.0 else -1.0
    o[O.duty] = 1.0
    o[O.command_B] = 0.0


#: the parameters the cascade position -> speed -> force reads (position_bang_bang and
#: dual_pressure both begin with these, in this order)
CASCADE_P = slots("kx", "a_brake", "kv", "ki", "f_band", "tol", "tau", "i_max", "f_max",
                  "v_stop", "t_lag", "e_int", "f_fric", "i_rest")
#: the states of the cascade and of its force loop (both controllers have exactly these)
CASCADE_S = slots("x_prev", "v", "init", "integral", "f_target", "f_prev", "f_init", "f_rate",
                  "locked")
#: the dimension of every parameter of the cascade (and of the plant's)
_CASCADE_DIMENSIONS = {
    "kx": "frequency",  # v* = kx e [1/s]
    "a_brake": "acceleration",
    "kv": "viscous",  # F* = kv (v* - v) [N s/m]
    "ki": "stiffness_rate",  # dI/dt = ki e [N/(m s)]
    "f_band": "force", "tol": "length", "tau": "time", "i_max": "force", "f_max": "force",
    "v_stop": "velocity", "t_lag": "time", "e_int": "length", "f_fric": "force",
    "i_rest": "count", **_PLANT_DIMENSIONS,
}


def _cascade_force(p: np.ndarray, s: np.ndarray, e: float, v: float, dt: float) -> float:
    """The cascade's force target [N] from the position error ``e`` [m] and speed ``v``.

    ``v* = sign(e) min(kx |e|, sqrt(2 a_brake |e|))``; ``F* = kv (v* - v) + f_fric
    sign(e) + I`` clamped to ``f_max``, with ``dI/dt = ki e`` inside ``e_int`` (reset
    outside it, frozen inside ``tol``, clamped to ``i_max``).  With ``i_rest`` = 1
    the integral also runs outside ``e_int`` while the piston is slower than the
    speed wanted at ``e_int``, ``kx e_int`` (stuck on friction short of the target),
    on the error clamped to ``e_int``.  Parameters ``CASCADE_P``; states ``integral``
    and ``f_target``.
    """
    kx, a_brake, kv, ki, tol = (p[CASCADE_P.kx], p[CASCADE_P.a_brake], p[CASCADE_P.kv],
                                p[CASCADE_P.ki], p[CASCADE_P.tol])
    i_max, f_max, e_int, f_fric = (p[CASCADE_P.i_max], p[CASCADE_P.f_max], p[CASCADE_P.e_int],
                                   p[CASCADE_P.f_fric])
    ae = abs(e)
    v_want = min(kx * ae, math.sqrt(2.0 * a_brake * ae))
    if e < 0.0:
        v_want = -v_want
    if ae > e_int and p[CASCADE_P.i_rest] > 0.5 and abs(v) < kx * e_int:
        # stuck beyond e_int (friction holds it; slower than the speed wanted at e_int):
        # integrate the error clamped to e_int, so that the force grows slowly until
        # the piston breaks away
        e_c = e_int if e > 0.0 else -e_int
        s[CASCADE_S.integral] = min(i_max, max(-i_max, s[CASCADE_S.integral] + ki * e_c * dt))
    elif ae > e_int:
        # far from the target and moving: no integral (no wind-up during the travel)
        s[CASCADE_S.integral] = 0.0
    elif ae > tol:
        s[CASCADE_S.integral] = min(i_max, max(-i_max, s[CASCADE_S.integral] + ki * e * dt))
    f_ff = 0.0
    if ae > tol:
        f_ff = f_fric if e > 0.0 else -f_fric
    f_target = min(f_max, max(-f_max, kv * (v_want - v) + f_ff + s[CASCADE_S.integral]))
    s[CASCADE_S.f_target] = f_target
    return f_target


def _led_force(s: np.ndarray, f_p: float, tau: float, t_lag: float, dt: float) -> float:
    """The force the valve in flight will have made: ``f_p + t_lag dF/dt``, the rate
    filtered over ``tau`` (states ``f_prev``, ``f_init``, ``f_rate`` of ``CASCADE_S``)."""
    if s[CASCADE_S.f_init] == 0.0:
        s[CASCADE_S.f_init] = 1.0
        s[CASCADE_S.f_prev] = f_p
    s[CASCADE_S.f_rate] = s[CASCADE_S.f_rate] + dt / (tau + dt) * (
        (f_p - s[CASCADE_S.f_prev]) / dt - s[CASCADE_S.f_rate])
    s[CASCADE_S.f_prev] = f_p
    return f_p + t_lag * s[CASCADE_S.f_rate]


def _force_command(s: np.ndarray, ae: float, v: float, tol: float, v_stop: float,
                   f_target: float, f_p: float, f_band: float) -> float:
    """+1 (more force), -1 (less) or 0 (hold) outside ``f_band``; the in-position lock
    (state ``locked``) holds at rest inside ``tol`` until the error exceeds ``2 tol``."""
    if ae <= tol and abs(v) < v_stop:
        s[CASCADE_S.locked] = 1.0
    elif ae > 2.0 * tol:
        s[CASCADE_S.locked] = 0.0
    command = 0.0
    if s[CASCADE_S.locked] == 0.0:
        if f_target - f_p > f_band:
            command = 1.0
        elif f_target - f_p < -f_band:
            command = -1.0
    return command


def _flow_root(p_up: float, p_down: float) -> float:
    """``sqrt(p_up^2 - p_down^2)`` [Pa], 0 when nothing flows.  Over ``p_supply`` it is
    the share of the choked flow from the supply that a valve path passes from
    ``p_up`` to ``p_down`` [Pa abs], ``(p_up / p_supply) sqrt(1 - r^2)`` with ``r =
    p_down / p_up``: a smooth stand-in for ISO 6358's law, 1 from the supply to a
    vacuum, 0 from the supply to the supply."""
    pd = max(0.0, p_down)
    d = p_up * p_up - pd * pd
    if d <= 0.0 or p_up <= 0.0:
        return 0.0
    return math.sqrt(d)


def _end_scale(x_sched: float, direction: float, x: float, pA: float, pB: float,
               p_supply: float, p0: float, A_cap: float, A_ann: float, stroke: float,
               V_A0: float, V_B0: float) -> float:
    """How much faster the force loop is at ``x`` [m] than in a chamber of length
    ``x_sched`` [m] [-]: ``x_sched (qA A_cap / V_A + qB A_ann / V_B)``, at least 1.

    A valve opening changes the pressure force at a rate proportional to
    ``A_cap / V_A + A_ann / V_B``, the chamber volumes ``V_A = V_A0 + A_cap x`` and
    ``V_B = V_B0 + A_ann (stroke - x)`` [m^3] (``V_B0`` = 0: a vented rod side, no
    term), each weighted by ``q``, the share of the choked flow its path passes in
    the ``direction`` commanded (+1: A charges from the supply and B exhausts, -1 the
    reverse; :func:`_flow_root` of the measured pressures [Pa abs] over
    ``p_supply``).  Near an end stop the dead volume is small and the rate up to 10
    times that of mid-stroke.  ``x_sched`` = 0 gives 1 (no schedule).  Written with
    one division, which costs most on an 8-bit controller without a floating-point
    unit.
    """
    xc = min(stroke, max(0.0, x))
    if direction > 0.0:
        rA = _flow_root(p_supply, pA)
        rB = _flow_root(pB, p0)
    else:
        rA = _flow_root(pA, p0)
        rB = _flow_root(p_supply, pB)
    V_A = max(1e-12, V_A0 + A_cap * xc)
    num = rA * A_cap
    den = p_supply * V_A
    if V_B0 > 0.0:
        V_B = max(1e-12, V_B0 + A_ann * (stroke - xc))
        num = num * V_B + rB * A_ann * V_A
        den = den * V_B
    if den <= 0.0:
        return 1.0
    return max(1.0, x_sched * num / den)


def _pulse_limit(s: np.ndarray, k_since: int, command: float, scale: float) -> float:
    """At most one scan of command in ``scale`` scans: a command passes when at least
    ``scale`` scans have gone by since the last one that passed (state ``k_since``,
    the scans counted), else the valve holds; so the valve's mean opening, and with it
    the force rate, is cut by the schedule's factor.  ``scale`` = 1 passes every one."""
    s[k_since] = min(1e6, s[k_since] + 1.0)
    if command != 0.0:
        if s[k_since] >= scale - 1e-9:
            s[k_since] = 0.0
        else:
            command = 0.0
    return command


BANG_BANG_P = slots(*CASCADE_P._fields, "x_sched", "f_near", "A_cap", "A_ann", "A_rod", "p0",
                    "stroke", "V_A0", "V_B0")
BANG_BANG_S = slots(*CASCADE_S._fields, "since")


@controller(
    BANG_BANG_P, BANG_BANG_S, setpoint="length",
    defaults={"kx": 20.0, "a_brake": 8.0, "kv": 1500.0, "ki": 5e5, "f_band": 10.0,
              "tol": 0.03e-3, "tau": 3e-3, "i_max": 300.0, "f_max": 2000.0, "v_stop": 0.002,
              "t_lag": 7e-3, "e_int": 1e-3, "f_fric": 40.0, "i_rest": 1.0, "x_sched": 0.05,
              "f_near": 400.0,
              **_PLANT, **_GEOMETRY},
    dimensions={**_CASCADE_DIMENSIONS, "x_sched": "length", "f_near": "force",
                **_GEOMETRY_DIMENSIONS}, positive=("tau", "f_band", "kx", "a_brake"),
    description="cascade position -> speed -> force, bang-bang on the pressure force")
def position_bang_bang_step(p: np.ndarray, s: np.ndarray, i: np.ndarray,
                            o: np.ndarray) -> None:
    """Cascade position control for a closed-centre valve: position -> speed -> force,
    the innermost loop bang-bang on the force of the measured chamber pressures.

    Position loop: the speed wanted is ``v* = sign(e) min(kx |e|, sqrt(2 a_brake |e|))``
    (linear near the target, the braking parabola far from it).  Speed loop:
    ``F* = kv (v* - v) + I`` clamped to ``f_max``, with ``dI/dt = ki e`` (clamped to
    ``i_max``, frozen inside ``tol``): the integral of the position error supplies
    the force that friction and the load need at standstill.  Force loop, every
    scan: the pneumatic force from the measured pressures,
    ``F = pA A_cap - pB A_ann - p0 A_rod`` (seed Eq. 5), is driven towards ``F*``:
    extend (+1) when ``F* - F > f_band``, retract (-1) when below ``-f_band``, the
    closed centre in between.  Inside ``tol`` and slower than ``v_stop`` the valve
    holds (in-position lock).  A one-scan command opens the spool only partly (its
    ramp), so near the target the loop meters small amounts of air.

    Near an end stop the dead volume is small and the same opening changes the force
    up to 10 times faster than in mid-stroke, so that the force loop limit-cycles
    (+-300 N, the piston bouncing on the stop).  There, while the force error is
    within ``f_near``, the valve gets at most one scan of command in ``scale``
    scans, ``scale = x_sched (qA A_cap / V_A + qB A_ann / V_B)`` (at least 1; the
    chamber volumes from ``x``, the stroke and the dead volumes ``V_A0``, ``V_B0``;
    ``q`` each path's share of the choked flow in the commanded direction, see
    :func:`_end_scale`): the force rate is cut back to about that of mid-stroke.
    With ``x_sched`` = 50 mm the schedule is 1 (no change) from 50 to 355 mm on the
    seed's cylinder even at full flow, wider at the pressures of a run.  With
    ``i_rest`` = 1 the integral also runs while the piston is stuck beyond
    ``e_int`` (see :func:`_cascade_force`).
    """
    f_band, tol, tau, v_stop, t_lag = (p[BANG_BANG_P.f_band], p[BANG_BANG_P.tol],
                                       p[BANG_BANG_P.tau], p[BANG_BANG_P.v_stop],
                                       p[BANG_BANG_P.t_lag])
    A_cap, A_ann, A_rod, p0 = (p[BANG_BANG_P.A_cap], p[BANG_BANG_P.A_ann],
                               p[BANG_BANG_P.A_rod], p[BANG_BANG_P.p0])
    v = speed_estimate(tau, s, CASCADE_S.x_prev, CASCADE_S.v, CASCADE_S.init, i[I.x],
                        i[I.dt])
    e = i[I.setpoint] - i[I.x]
    ae = abs(e)
    f_target = _cascade_force(p, s, e, v, i[I.dt])
    f_now = pressure_force(i[I.pA], i[I.pB], A_cap, A_ann, p0, A_rod)
    f_p = _led_force(s, f_now, tau, t_lag, i[I.dt])
    stroke, V_A0, V_B0 = p[BANG_BANG_P.stroke], p[BANG_BANG_P.V_A0], p[BANG_BANG_P.V_B0]
    command = _force_command(s, ae, v, tol, v_stop, f_target, f_p, f_band)
    scale = 1.0
    if command != 0.0 and abs(f_target - f_p) <= p[BANG_BANG_P.f_near]:
        scale = _end_scale(p[BANG_BANG_P.x_sched], command, i[I.x], i[I.pA], i[I.pB],
                           i[I.p_supply], p0, A_cap, A_ann, stroke, V_A0, V_B0)
    o[O.command_A] = _pulse_limit(s, BANG_BANG_S.since, command, scale)
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


PID_P = slots("kp", "ki", "kd", "f_fric", "band", "tau", "i_max", "f_max", "e_int", "d_min",
              "f_scale", "f_band", "t_lag", "v_stop", "x_sched", "f_near", "A_cap", "A_ann",
              "A_rod", "p0", "stroke", "V_A0", "V_B0")
PID_S = slots("x_prev", "v", "init", "integral", "f_prev", "f_init", "f_rate", "locked")


@controller(
    PID_P, PID_S, setpoint="length", pwm=True,
    defaults={"kp": 3e4, "ki": 5e5, "kd": 800.0, "f_fric": 40.0, "band": 0.03e-3,
              "tau": 3e-3, "i_max": 300.0, "f_max": 2000.0, "e_int": 1e-3, "d_min": 0.1,
              "f_scale": 800.0, "f_band": 10.0, "t_lag": 7e-3, "v_stop": 0.002,
              "x_sched": 0.05, "f_near": 800.0, **_PLANT, **_GEOMETRY},
    dimensions={"kp": "stiffness",  # F* = kp e [N/m]
                "ki": "stiffness_rate",  # dI/dt = ki e [N/(m s)]
                "kd": "viscous", "f_fric": "force", "band": "length", "tau": "time",
                "i_max": "force", "f_max": "force", "e_int": "length",
                "d_min": "ratio", "f_scale": "force", "f_band": "force",
                "t_lag": "time", "v_stop": "velocity", "x_sched": "length",
                "f_near": "force", **_PLANT_DIMENSIONS, **_GEOMETRY_DIMENSIONS},
    positive=("kp", "tau", "f_scale"),
    description="PWM + PID position control with friction compensation")
def position_pid_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """PWM + PID position control with friction compensation (after van Varseveld and
    Bone 1997), the duty set from the error of the measured pressure force.

    The PID asks for a force ``F* = kp e + I - kd v + f_fric sign(e)`` (``dI/dt =
    ki e`` inside ``e_int``, clamped to ``i_max``; the friction-compensating term
    outside the dead band ``band``), clamped to ``f_max``.  The valve goes towards
    the sign of ``F* - F`` with the duty ``d_min + |F* - F| / f_scale`` (at most 1),
    where ``F = pA A_cap - pB A_ann - p0 A_rod + t_lag dF/dt`` is the measured
    pressure force, led by the valve's lag; it holds (closed centre) when
    ``|F* - F| < f_band`` or inside the dead band at rest.  The duty is taken at
    the start of every PWM period.  Near an end stop, while ``|F* - F| <= f_near``,
    the duty is divided by the schedule of ``position_bang_bang`` (:func:`_end_scale`
    with ``x_sched``): there the same opening changes the force up to 10 times faster.
    """
    kp, ki, kd, f_fric, band, tau, i_max, f_max, e_int, d_min, f_scale, f_band, t_lag = (
        p[PID_P.kp], p[PID_P.ki], p[PID_P.kd], p[PID_P.f_fric], p[PID_P.band], p[PID_P.tau],
        p[PID_P.i_max], p[PID_P.f_max], p[PID_P.e_int], p[PID_P.d_min], p[PID_P.f_scale],
        p[PID_P.f_band], p[PID_P.t_lag])
    v_stop, A_cap, A_ann, A_rod, p0 = (p[PID_P.v_stop], p[PID_P.A_cap], p[PID_P.A_ann],
                                       p[PID_P.A_rod], p[PID_P.p0])
    v = speed_estimate(tau, s, PID_S.x_prev, PID_S.v, PID_S.init, i[I.x], i[I.dt])
    e = i[I.setpoint] - i[I.x]
    ae = abs(e)
    if ae > e_int:
        s[PID_S.integral] = 0.0
    elif ae > band:
        s[PID_S.integral] = min(i_max, max(-i_max, s[PID_S.integral] + ki * e * i[I.dt]))
    f_ff = 0.0
    if ae > band:
        f_ff = f_fric if e > 0.0 else -f_fric
    f_target = min(f_max, max(-f_max, kp * e + s[PID_S.integral] - kd * v + f_ff))
    f_p = pressure_force(i[I.pA], i[I.pB], A_cap, A_ann, p0, A_rod)
    if s[PID_S.f_init] == 0.0:
        s[PID_S.f_init] = 1.0
        s[PID_S.f_prev] = f_p
    s[PID_S.f_rate] = s[PID_S.f_rate] + i[I.dt] / (tau + i[I.dt]) * (
        (f_p - s[PID_S.f_prev]) / i[I.dt] - s[PID_S.f_rate])
    s[PID_S.f_prev] = f_p
    df = f_target - (f_p + t_lag * s[PID_S.f_rate])
    if ae <= band and abs(v) < v_stop:  # in-position lock, released beyond 2 band
        s[PID_S.locked] = 1.0
    elif ae > 2.0 * band:
        s[PID_S.locked] = 0.0
    if s[PID_S.locked] > 0.5 or abs(df) < f_band:
        o[O.command_A] = 0.0
        o[O.duty] = 0.0
    else:
        o[O.command_A] = 1.0 if df > 0.0 else -1.0
        scale = 1.0
        if abs(df) <= p[PID_P.f_near]:
            scale = _end_scale(p[PID_P.x_sched], df, i[I.x], i[I.pA], i[I.pB],
                               i[I.p_supply], p0, A_cap, A_ann, p[PID_P.stroke],
                               p[PID_P.V_A0], p[PID_P.V_B0])
        o[O.duty] = min(1.0, d_min + abs(df) / f_scale) / scale
    o[O.command_B] = 0.0


def _pressure_command(p_meas: float, p_target: float, band: float) -> float:
    """Charge (+1) below the band, exhaust (-1) above it, hold (0) inside."""
    if p_meas < p_target - band:
        return 1.0
    if p_meas > p_target + band:
        return -1.0
    return 0.0


FORCE_P = slots("band", "t_lag", "tau", "A_cap", "A_ann", "A_rod", "p0")
FORCE_S = slots("p_target", "pA_prev", "init", "pA_rate")


@controller(
    FORCE_P, FORCE_S, setpoint="force", arrangement="pair",
    defaults={"band": 0.018e5, "t_lag": 0.0, "tau": 10e-3, **_PLANT},
    dimensions={"band": "pressure_difference", "t_lag": "time", "tau": "time",
                **_PLANT_DIMENSIONS},
    positive=("band", "tau"),
    description="force control through the chamber pressure difference")
def force_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Force control through the chamber pressure difference, one 3/3 valve per chamber.

    The pneumatic force is ``pA A_D - pB A_d - p0 A_rod`` (seed Eq. 5); chamber B
    is vented, so the force set-point [N] becomes a target for pA, held within
    ``band`` [Pa] by charging, holding or exhausting chamber A.  The pressure
    compared is the measured pA led by the valve's lag, ``pA + t_lag dpA/dt`` (the
    rate filtered with ``tau``), so that the valve closes before the target is passed.
    """
    band, t_lag, tau, A_cap, A_ann, A_rod, p0 = (
        p[FORCE_P.band], p[FORCE_P.t_lag], p[FORCE_P.tau], p[FORCE_P.A_cap], p[FORCE_P.A_ann],
        p[FORCE_P.A_rod], p[FORCE_P.p0])
    p_target = (i[I.setpoint] + i[I.pB] * A_ann + p0 * A_rod) / A_cap
    if s[FORCE_S.init] == 0.0:
        s[FORCE_S.init] = 1.0
        s[FORCE_S.pA_prev] = i[I.pA]
    s[FORCE_S.pA_rate] = s[FORCE_S.pA_rate] + i[I.dt] / (tau + i[I.dt]) * (
        (i[I.pA] - s[FORCE_S.pA_prev]) / i[I.dt] - s[FORCE_S.pA_rate])
    s[FORCE_S.pA_prev] = i[I.pA]
    o[O.command_A] = _pressure_command(i[I.pA] + t_lag * s[FORCE_S.pA_rate], p_target, band)
    o[O.command_B] = -1.0
    o[O.duty] = 1.0
    s[FORCE_S.p_target] = p_target


DUAL_P = slots(*CASCADE_P._fields, "band_B", "margin", "single", "f_assist", "A_cap", "A_ann",
               "A_rod", "p0")


@controller(
    DUAL_P, CASCADE_S, setpoint="length", arrangement="pair",
    defaults={"kx": 25.0, "a_brake": 8.0, "kv": 1500.0, "ki": 3e5, "f_band": 10.0,
              "tol": 0.03e-3, "tau": 3e-3, "i_max": 2000.0, "f_max": 2000.0, "v_stop": 0.002,
              "t_lag": 7e-3, "e_int": 7e-3, "f_fric": 40.0, "i_rest": 0.0, "band_B": 0.05e5,
              "margin": 0.3e5, "single": 0.0, "f_assist": 50.0, **_PLANT},
    dimensions={**_CASCADE_DIMENSIONS, "band_B": "pressure_difference",
                "margin": "pressure_difference", "single": "count", "f_assist": "force"},
    positive=("tau", "f_band", "kx", "a_brake", "band_B"),
    description="the seed's dual-pressure position control (B held high)")
def dual_pressure_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """The seed's recommendation: chamber B held near the supply pressure, the pressure
    difference controlled for position, one 3/3 valve per chamber.

    The force wanted comes from the cascade of ``position_bang_bang`` (position ->
    speed -> force: ``v* = sign(e) min(kx |e|, sqrt(2 a_brake |e|))``, ``F* = kv (v* -
    v) + f_fric sign(e) + I``).  Chamber B's valve keeps pB within ``band_B`` of
    ``p_supply - margin`` (charge below, exhaust above, hold inside), so both
    chambers stay dense and stiff; chamber A's valve drives the measured force
    ``pA A_cap - pB A_ann - p0 A_rod`` (seed Eq. 5, led by ``t_lag`` times its rate)
    to ``F*``: charge above ``f_band``, exhaust below ``-f_band``, hold between and
    when in position.  When the force error exceeds ``f_assist`` chamber B helps:
    it exhausts when more force is wanted (near the supply pressure chamber A fills
    slowly, while B empties at choked flow) and charges when less is wanted.  With
    ``single`` = 1 chamber B is vented instead: the usual single-chamber control, for
    the comparison of stiffness.
    """
    f_band, tol, tau, v_stop, t_lag = (p[DUAL_P.f_band], p[DUAL_P.tol], p[DUAL_P.tau],
                                       p[DUAL_P.v_stop], p[DUAL_P.t_lag])
    band_B, margin, single, f_assist, A_cap, A_ann, A_rod, p0 = (
        p[DUAL_P.band_B], p[DUAL_P.margin], p[DUAL_P.single], p[DUAL_P.f_assist],
        p[DUAL_P.A_cap], p[DUAL_P.A_ann], p[DUAL_P.A_rod], p[DUAL_P.p0])
    v = speed_estimate(tau, s, CASCADE_S.x_prev, CASCADE_S.v, CASCADE_S.init, i[I.x],
                        i[I.dt])
    e = i[I.setpoint] - i[I.x]
    ae = abs(e)
    f_target = _cascade_force(p, s, e, v, i[I.dt])
    if single > 0.5:
        o[O.command_B] = -1.0
    else:
        o[O.command_B] = _pressure_command(i[I.pB], i[I.p_supply] - margin, band_B)
    f_now = pressure_force(i[I.pA], i[I.pB], A_cap, A_ann, p0, A_rod)
    f_p = _led_force(s, f_now, tau, t_lag, i[I.dt])
    command = _force_command(s, ae, v, tol, v_stop, f_target, f_p, f_band)
    o[O.command_A] = command
    if single < 0.5 and s[CASCADE_S.locked] == 0.0 and abs(f_target - f_p) > f_assist:
        # a large force error: chamber B helps (exhausting B raises the force fast,
        # charging it lowers it); its pressure hold resumes once the error is small
        o[O.command_B] = -1.0 if f_target > f_p else 1.0
    o[O.duty] = 1.0


def _specs(*steps: object) -> dict[str, ControllerSpec]:
    out = {}
    for step in steps:
        spec = spec_of(step)  # type: ignore[arg-type]
        assert spec is not None
        out[spec.name] = spec
    return out


#: the built-in controllers by name, in the order docs/control.md describes them
CONTROLLERS: dict[str, ControllerSpec] = _specs(
    sequencer_step, speed_pwm_step, position_bang_bang_step, position_pid_step, force_step,
    dual_pressure_step, *SERVO_STEPS, *REGULATED_STEPS)
