"""The controllers: each a step function over fixed-size arrays (see ``interface``).

Conventions of every step: ``p`` parameters in the order of the spec's ``params``,
``s`` states in the order of its ``states`` (all zero at the start), ``i`` the
inputs, ``o`` the outputs.  Speeds are estimated from the measured position by a
first-order filtered difference, as a PLC would.
"""

from __future__ import annotations

import numpy as np

from pneumo.control.interface import (
    I_DT,
    I_LIM_EXT,
    I_LIM_RET,
    I_PA,
    I_PB,
    I_PS,
    I_SP,
    I_T,
    I_X,
    O_A,
    O_B,
    O_DUTY,
    ControllerSpec,
)


def sequencer_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """End-to-end strokes on the limit switches, a dwell at each end, ``cycles`` cycles.

    States: phase (0 extending, 1 dwell out, 2 retracting, 3 dwell in, 4 done), the
    time the phase began, cycles completed.
    """
    dwell = p[0]
    cycles = p[1]
    t = i[I_T]
    if s[0] == 0.0 and i[I_LIM_EXT] > 0.5:
        s[0] = 1.0
        s[1] = t
    elif s[0] == 1.0 and t - s[1] >= dwell:
        s[0] = 2.0
        s[1] = t
    elif s[0] == 2.0 and i[I_LIM_RET] > 0.5:
        s[0] = 3.0
        s[1] = t
    elif s[0] == 3.0 and t - s[1] >= dwell:
        s[2] = s[2] + 1.0
        s[1] = t
        s[0] = 0.0 if s[2] < cycles else 4.0
    o[O_A] = 1.0 if s[0] <= 1.0 else -1.0
    o[O_B] = 0.0
    o[O_DUTY] = 1.0


def _speed_estimate(p_tau: float, s: np.ndarray, k_x: int, k_v: int, k_init: int,
                    x: float, dt: float) -> float:
    """Filtered difference of the measured position [m/s]; updates the states."""
    if s[k_init] == 0.0:
        s[k_init] = 1.0
        s[k_x] = x
        s[k_v] = 0.0
        return 0.0
    raw = (x - s[k_x]) / dt
    alpha = dt / (p_tau + dt)
    s[k_v] = s[k_v] + alpha * (raw - s[k_v])
    s[k_x] = x
    return s[k_v]


def speed_pwm_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Speed control with a closed-centre valve by PWM: feed-forward duty plus PI on speed.

    Extends at the set speed ``i[I_SP]`` [m/s]; the duty of the extend pulses is
    ``v_set / v_free + kp e + ki integral(e)``, clamped to [0, 1].
    """
    v_free, kp, ki, tau = p[0], p[1], p[2], p[3]
    v = _speed_estimate(tau, s, 0, 1, 2, i[I_X], i[I_DT])
    e = i[I_SP] - v
    duty = i[I_SP] / v_free + kp * e + ki * s[3]
    if 0.0 < duty < 1.0:
        s[3] = s[3] + e * i[I_DT]  # integrate only while not saturated (anti-windup)
    o[O_A] = 1.0
    o[O_B] = 0.0
    o[O_DUTY] = min(1.0, max(0.0, duty))


def position_bang_bang_step(p: np.ndarray, s: np.ndarray, i: np.ndarray,
                            o: np.ndarray) -> None:
    """Bang-bang position control for a closed-centre valve: full flow, active braking,
    then adaptive correction pulses.

    Move: drive towards the set-point at full flow until the estimated stopping
    distance ``v^2 / (2 a_brake) + |v| t_lead`` reaches the remaining distance.
    Brake: reverse the valve (counter-pressure) until the speed falls below
    ``v_rev``, then close it; ``a_brake`` adapts after every stop from where it
    stopped (short: brake later; past the target: brake earlier).  Correct: once
    stopped (``|v| < v_stop`` for ``t_settle``) outside ``tol``, a pulse of
    ``pulse_min + k |e|`` seconds (at most ``pulse_max``) towards the set-point;
    the pulse gain ``k`` adapts from the displacement each pulse gave.

    States: filter (x, v, init), phase (0 moving, 1 braking, 2 correcting), a_brake,
    time the phase began, target of the move, end of the current pulse, its
    direction, pulse gain k, position and error where the pulse began.
    """
    tol, t_lead, a0, v_stop, t_settle, k0, pulse_min, tau, v_rev, pulse_max = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    t = i[I_T]
    x = i[I_X]
    v = _speed_estimate(tau, s, 0, 1, 2, x, i[I_DT])
    e = i[I_SP] - x
    d = 1.0 if e > 0.0 else -1.0
    if s[4] == 0.0:
        s[4] = a0
        s[10] = k0
    if s[6] != i[I_SP]:  # a new set-point: move
        s[6] = i[I_SP]
        s[3] = 0.0
        s[5] = t
        s[7] = 0.0
    command = 0.0
    if s[3] == 0.0:
        stopping = v * v / (2.0 * s[4]) + abs(v) * t_lead
        if abs(e) <= tol or (v * d > 0.0 and abs(e) <= stopping):
            s[3] = 1.0
            s[5] = t
            s[9] = d
            if v * d > v_rev:
                command = -d
        else:
            command = d
    elif s[3] == 1.0:
        if s[9] * v > v_rev and t - s[5] < 0.2:
            command = -s[9]  # counter-pressure while still fast
        elif abs(v) < v_stop and t - s[5] >= t_settle:
            if abs(e) > tol and e * s[9] < 0.0:
                s[4] = s[4] * 0.8  # it went past: brake earlier next time
            elif abs(e) > tol:
                s[4] = s[4] * 1.25  # it stopped short: brake later
            s[3] = 2.0
            s[5] = t
    elif t < s[7]:
        command = s[8]  # a correction pulse is running
    elif abs(v) < v_stop and t - s[5] >= t_settle:
        if s[7] > 0.0:  # adapt the pulse gain from what the last pulse did
            moved = (x - s[11]) * s[8]
            wanted = s[12]
            if moved < 0.3 * wanted:
                s[10] = min(s[10] * 1.3, 50.0 * k0)
            elif moved > 1.5 * wanted:
                s[10] = max(s[10] * 0.7, 0.02 * k0)
            s[7] = 0.0
        if abs(e) > tol:
            s[7] = t + min(pulse_max, pulse_min + s[10] * abs(e))
            s[8] = d
            s[11] = x
            s[12] = abs(e)
            s[5] = s[7]
            command = d
    o[O_A] = command
    o[O_B] = 0.0
    o[O_DUTY] = 1.0


def position_pid_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """PWM + PID position control with friction compensation (van Varseveld and Bone 1997).

    ``u = kp e + ki integral(e) - kd v``; outside the dead band the duty is
    ``d_fric + |u|`` (the friction-compensating offset the valve needs to move the
    piston at all), in the direction of ``u``; inside it the valve holds.
    """
    kp, ki, kd, d_fric, band, tau, i_max = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    v = _speed_estimate(tau, s, 0, 1, 2, i[I_X], i[I_DT])
    e = i[I_SP] - i[I_X]
    if abs(e) > band:
        s[3] = min(i_max, max(-i_max, s[3] + e * i[I_DT]))
        u = kp * e + ki * s[3] - kd * v
        o[O_A] = 1.0 if u > 0.0 else -1.0
        o[O_DUTY] = min(1.0, d_fric + abs(u))
    else:
        o[O_A] = 0.0
        o[O_DUTY] = 1.0
    o[O_B] = 0.0


def _pressure_command(p_meas: float, p_target: float, band: float) -> float:
    """Charge (+1) below the band, exhaust (-1) above it, hold (0) inside."""
    if p_meas < p_target - band:
        return 1.0
    if p_meas > p_target + band:
        return -1.0
    return 0.0


def force_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Force control through the chamber pressure difference, one 3/3 valve per chamber.

    The pneumatic force is ``pA A_D - pB A_d - p0 A_rod`` (seed Eq. 5); chamber B
    is vented, so the force set-point ``i[I_SP]`` [N] becomes a target for pA,
    held within ``band`` [Pa] by charging, holding or exhausting chamber A.
    """
    band, A_cap, A_ann, A_rod, p0 = p[0], p[1], p[2], p[3], p[4]
    p_target = (i[I_SP] + i[I_PB] * A_ann + p0 * A_rod) / A_cap
    o[O_A] = _pressure_command(i[I_PA], p_target, band)
    o[O_B] = -1.0
    o[O_DUTY] = 1.0
    s[0] = p_target


def dual_pressure_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """The seed's recommendation: chamber B held near the supply pressure and the
    pressure difference controlled for position.

    A PID on position gives the force the piston needs; with pB measured the
    target for pA follows from the force balance (seed Eq. 5), held within
    ``band`` by chamber A's valve; chamber B's valve keeps pB within ``band`` of
    ``p_supply - margin``.  With ``single`` = 1 chamber B is vented instead: the
    usual single-chamber control, for comparison of stiffness.
    """
    kp, ki, kd, band, margin, single, A_cap, A_ann, A_rod, p0, tau, i_max = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11])
    v = _speed_estimate(tau, s, 0, 1, 2, i[I_X], i[I_DT])
    e = i[I_SP] - i[I_X]
    s[3] = min(i_max, max(-i_max, s[3] + e * i[I_DT]))
    force = kp * e + ki * s[3] - kd * v
    if single > 0.5:
        o[O_B] = -1.0
    else:
        o[O_B] = _pressure_command(i[I_PB], i[I_PS] - margin, band)
    p_target = (force + i[I_PB] * A_ann + p0 * A_rod) / A_cap
    p_target = min(i[I_PS], max(p0, p_target))
    o[O_A] = _pressure_command(i[I_PA], p_target, band)
    o[O_DUTY] = 1.0
    s[4] = p_target


_PLANT = {"A_cap": None, "A_ann": None, "A_rod": None, "p0": None}

CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in (
        ControllerSpec(
            "sequencer", "end-to-end strokes on the limit switches, dwell, N cycles",
            sequencer_step, ("dwell", "cycles"), {"dwell": 0.2, "cycles": 3.0},
            ("phase", "t_phase", "count"), "none", "single", False, ("cycles",)),
        ControllerSpec(
            "speed_pwm", "speed control by PWM of a closed-centre valve",
            speed_pwm_step, ("v_free", "kp", "ki", "tau"),
            {"v_free": 1.0, "kp": 0.5, "ki": 5.0, "tau": 5e-3},
            ("x_prev", "v", "init", "integral"), "velocity", "single", True,
            ("v_free", "tau")),
        ControllerSpec(
            "position_bang_bang", "bang-bang position control with adaptive braking",
            position_bang_bang_step,
            ("tol", "t_lead", "a_brake", "v_stop", "t_settle", "k_pulse", "pulse_min", "tau",
             "v_rev", "pulse_max"),
            {"tol": 0.05e-3, "t_lead": 0.006, "a_brake": 20.0, "v_stop": 0.005,
             "t_settle": 0.03, "k_pulse": 2.0, "pulse_min": 0.001, "tau": 3e-3,
             "v_rev": 0.1, "pulse_max": 0.02},
            ("x_prev", "v", "init", "phase", "a_brake", "t_phase", "target", "t_pulse_end",
             "pulse_direction", "move_direction", "k_pulse", "x_pulse", "e_pulse"),
            "length", "single", False, ("a_brake", "tau", "v_stop")),
        ControllerSpec(
            "position_pid", "PWM + PID position control with friction compensation",
            position_pid_step, ("kp", "ki", "kd", "d_fric", "band", "tau", "i_max"),
            {"kp": 40.0, "ki": 20.0, "kd": 1.0, "d_fric": 0.25, "band": 0.05e-3,
             "tau": 3e-3, "i_max": 0.01},
            ("x_prev", "v", "init", "integral"), "length", "single", True,
            ("kp", "tau", "i_max")),
        ControllerSpec(
            "force", "force control through the chamber pressure difference",
            force_step, ("band", "A_cap", "A_ann", "A_rod", "p0"),
            {"band": 0.01e5, **_PLANT}, ("p_target",), "force", "pair", False, ("band",)),
        ControllerSpec(
            "dual_pressure", "the seed's dual-pressure position control (B held high)",
            dual_pressure_step,
            ("kp", "ki", "kd", "band", "margin", "single", "A_cap", "A_ann", "A_rod", "p0",
             "tau", "i_max"),
            {"kp": 2e5, "ki": 2e5, "kd": 2e3, "band": 0.02e5, "margin": 0.3e5,
             "single": 0.0, **_PLANT, "tau": 3e-3, "i_max": 0.01},
            ("x_prev", "v", "init", "integral", "p_target"), "length", "pair", False,
            ("band", "tau")),
    )
}

