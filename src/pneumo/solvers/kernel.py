"""Right-hand side, state events and event maps of an assembled circuit.

These functions know states, flows and modes, not components.  They are plain
Python for the reference solver and are compiled by numba for the fast one
(see :mod:`pneumo._jit`).

A cylinder's hybrid mode is 0 (at rest: stuck or against an end stop), +1
(sliding while extending) or -1 (sliding while retracting).  Each cylinder has
two event functions that trigger when they become positive:

* at rest: ``|F| - F_s`` (``F - F_s`` on the retracted stop, ``-F - F_s`` on
  the extended stop): the driving force breaks the piston away;
* sliding in direction s: ``-s v`` (the velocity passes through zero) and
  ``s x - x_stop`` (the piston reaches the end stop ahead of it).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from pneumo._jit import allocating, jitable
from pneumo.circuit.layout import (
    CHAMBER,
    GAS,
    ISO6358,
    ISOTHERMAL,
    LINEAR,
    NODE,
    NOZZLE,
    PATH,
    PIPE,
    PISTON,
    POPPET,
    RESERVOIR,
    SPEAR,
    SPOOL,
    WALL,
    Inputs,
    PlantArrays,
)
from pneumo.physics.cushion import bumper_force, spear_opening
from pneumo.physics.fanno import fanno_pipe_flow
from pneumo.physics.flow import LAW_ISO6358, LAW_LINEAR, LAW_PIPE, restriction_flow
from pneumo.physics.gas import (
    internal_energy_rate,
    pressure_from_energy,
    temperature_from_energy,
    wall_heat_flow,
)
from pneumo.physics.lines import air_viscosity, linear_mass_flow
from pneumo.physics.mechanics import (
    breakaway_direction,
    driving_force,
    poppet_force,
    spring_force,
    stribeck_friction,
)
from pneumo.physics.pipeflow import isothermal_pipe_flow, segment_flow_rate
from pneumo.physics.spool import command_of_opening, spool_acceleration, spool_opening

#: column indices, by field name, of the layout's tables (named tuples of ints that
#: numba freezes into literals)
GF, NI, NF, PI = GAS.f, NODE.i, NODE.f, PATH.i
IF, ZF, PF, LF = ISO6358.f, NOZZLE.f, PIPE.f, LINEAR.f
BI, BF, QI, QF = PISTON.i, PISTON.f, POPPET.i, POPPET.f
SI, SF = SPEAR.i, SPEAR.f
OI, OF = SPOOL.i, SPOOL.f

#: the signals every evaluation fills: node pressure [Pa], temperature [K], volume
#: [m^3], path mass flow [kg/s], driving force of every piston and of every poppet [N]
Work = namedtuple("Work", ["p", "T", "V", "q", "Fd", "Fp"])

# event kinds
EV_PRIMARY = 0  # break-away from rest, or velocity through zero
EV_STOP = 1  # end stop reached

#: columns of the event log: time [s], cylinder, kind, mode before, mode after,
#: kinetic energy lost [J]
EVL_T, EVL_CYL, EVL_KIND, EVL_OLD, EVL_NEW, EVL_LOST = 0, 1, 2, 3, 4, 5


@allocating
def new_work(plant: PlantArrays) -> Work:
    """Work arrays sized for ``plant``."""
    n_nodes = plant.node_i.shape[0]
    return Work(np.empty(n_nodes), np.empty(n_nodes), np.empty(n_nodes),
                np.empty(plant.path_i.shape[0]), np.empty(plant.piston_i.shape[0]),
                np.empty(plant.poppet_i.shape[0]))


@jitable
def segment_of(t: float, seg_t: np.ndarray, start: int) -> int:
    """Index of the time segment that starts at or before ``t`` (right-continuous).

    The search starts at segment ``start`` (time only moves forward), so walking
    through a run costs one comparison per step, however many segments it has.
    """
    n = seg_t.size - 1
    s = start
    while s < n - 1 and t >= seg_t[s + 1]:
        s += 1
    return s


@jitable
def segment_opening(seg: int, e: int, t: float, u: Inputs) -> float:
    """Opening of path ``e`` at ``t``, linear inside segment ``seg`` [-]."""
    t0 = u.seg_t[seg]
    t1 = u.seg_t[seg + 1]
    o0 = u.seg_open[seg, e, 0]
    if t1 <= t0:
        return o0
    return o0 + (u.seg_open[seg, e, 1] - o0) * (t - t0) / (t1 - t0)


@jitable
def _deposit(node: int, q_in: float, h_in: float, node_i: np.ndarray, dy: np.ndarray) -> None:
    """Add a mass and enthalpy inflow to a volume, or book it against a reservoir."""
    if node_i[node, NI.kind] == RESERVOIR:
        aux = node_i[node, NI.aux]
        dy[aux] -= q_in
        dy[aux + 1] -= h_in
    else:
        s = node_i[node, NI.state]
        dy[s] += q_in
        dy[s + 1] += h_in


@jitable
def edge_opening(seg: int, e: int, t: float, y: np.ndarray, P: PlantArrays, u: Inputs
                 ) -> float:
    """Opening of path ``e`` [-]: its input, times its driving poppet's lift fraction, times
    the opening its spear leaves (an air cushion's bore), times the opening its
    proportional spool's position gives it."""
    opening = segment_opening(seg, e, t, u)
    poppet = P.path_i[e, PI.driver]
    if poppet >= 0:
        row = P.path_i[e, PI.block]
        fraction = y[P.poppet_i[poppet, QI.state]] / P.nozzle_f[row, ZF.full_lift]
        opening *= min(1.0, max(0.0, fraction))
    spear = P.path_i[e, PI.spear]
    if spear >= 0:
        x = y[P.piston_i[P.spear_i[spear, SI.piston], BI.state]]
        opening *= spear_opening(x, P.spear_f[spear, SF.x_open], P.spear_f[spear, SF.x_shut])
    spool = P.path_i[e, PI.spool]
    if spool >= 0:
        side = float(P.path_i[e, PI.spool_side])
        opening *= spool_opening(y[P.spool_i[spool, OI.state]], side,
                                 P.spool_f[spool, OF.overlap], P.spool_f[spool, OF.leak])
    return opening


@jitable
def edge_flow(e: int, opening: float, pa: float, Ta: float, pb: float, Tb: float,
              P: PlantArrays) -> tuple[float, float]:
    """Signed mass flow a to b of path ``e`` [kg/s] and the temperature it carries [K]."""
    if P.path_i[e, PI.one_way] == 1 and pa <= pb:
        return 0.0, Ta
    law = P.path_i[e, PI.law]
    row = P.path_i[e, PI.block]
    gas = P.gas
    if law in (LAW_PIPE, LAW_LINEAR):
        up, T_up, down, sign = pa, Ta, pb, 1.0
        if pa < pb:
            up, T_up, down, sign = pb, Tb, pa, -1.0
        if law == LAW_PIPE:
            pf = P.pipe_f
            if pf[row, PF.adiabatic] > 0.5:
                q = fanno_pipe_flow(up, down, T_up, pf[row, PF.diameter], pf[row, PF.length],
                                    pf[row, PF.roughness], air_viscosity(T_up), gas[GF.k],
                                    gas[GF.R])
            else:
                q = isothermal_pipe_flow(up, down, T_up, pf[row, PF.diameter],
                                         pf[row, PF.length], pf[row, PF.roughness],
                                         air_viscosity(T_up), gas[GF.R])
        else:
            q = linear_mass_flow(up, down, P.linear_f[row, LF.gain], P.linear_f[row, LF.dpc])
        return sign * opening * q, T_up
    if law == LAW_ISO6358:
        c = P.iso_f
        return restriction_flow(
            law, pa, Ta, pb, Tb, opening * c[row, IF.C], c[row, IF.b], c[row, IF.m],
            c[row, IF.dpc], 0.0, gas[GF.rho0], gas[GF.T0], c[row, IF.b_lam], gas[GF.k],
            gas[GF.R],
        )
    z = P.nozzle_f
    return restriction_flow(
        law, pa, Ta, pb, Tb, 0.0, 0.0, 0.5, 0.0, opening * z[row, ZF.area], gas[GF.rho0],
        gas[GF.T0], z[row, ZF.b_lam], gas[GF.k], gas[GF.R],
    )


@jitable
def evaluate(seg: int, t: float, y: np.ndarray, mode: np.ndarray, P: PlantArrays, u: Inputs,
             dy: np.ndarray, w: Work) -> bool:
    """Fill ``dy`` with the state derivatives and the work arrays with the signals.

    ``w.p``, ``w.T``, ``w.V`` get every node's pressure [Pa], temperature [K] and
    volume [m^3]; ``w.q`` every path's mass flow from its side a to side b [kg/s];
    ``w.Fd`` every piston's driving force except friction and ``w.Fp`` every poppet's
    opening force [N].  Openings are
    interpolated linearly inside segment ``seg`` of the inputs ``u``.  Returns False
    when a volume's mass, energy or volume is not positive (the caller must shorten
    its step).
    """
    gas, node_i, node_f, body_i, body_f = P.gas, P.node_i, P.node_f, P.piston_i, P.piston_f
    p, T, V, q, Fd = w.p, w.T, w.V, w.q, w.Fd
    R = gas[GF.R]
    k = gas[GF.k]
    cv = R / (k - 1.0)
    cp = cv + R
    for i in range(dy.size):
        dy[i] = 0.0
    ok = True
    # gas state of every node
    for i in range(node_i.shape[0]):
        kind = node_i[i, NI.kind]
        if kind == RESERVOIR:
            p[i] = node_f[i, NF.p]
            T[i] = node_f[i, NF.T]
            V[i] = 0.0
            continue
        if kind == CHAMBER:
            c = node_i[i, NI.piston]
            x = y[body_i[c, BI.state]]
            if node_f[i, NF.side] > 0.0:
                V[i] = node_f[i, NF.V0] + node_f[i, NF.area] * x
            else:
                V[i] = node_f[i, NF.V0] + node_f[i, NF.area] * (body_f[c, BF.stroke] - x)
        else:
            V[i] = node_f[i, NF.V0]
        s = node_i[i, NI.state]
        m = y[s]
        U = y[s + 1]
        if m <= 0.0 or U <= 0.0 or V[i] <= 0.0:
            ok = False
            p[i] = 1.0
            T[i] = 1.0
            continue
        if node_i[i, NI.thermal] == ISOTHERMAL:
            # the wall holds the gas at its temperature: p = m R T / V exactly
            T[i] = node_f[i, NF.T_wall]
            p[i] = m * R * T[i] / V[i]
        else:
            p[i] = pressure_from_energy(U, V[i], k)
            T[i] = temperature_from_energy(U, m, cv)
    # flows through the paths, accumulated into mass and enthalpy rates
    for e in range(P.path_i.shape[0]):
        a = P.path_i[e, PI.a]
        b = P.path_i[e, PI.b]
        sq = P.path_i[e, PI.state]
        if sq >= 0:
            # a segment with gas inertia: its flow is a state, the pressures accelerate it
            qe = y[sq]
            Te = T[a] if qe >= 0.0 else T[b]
            row = P.path_i[e, PI.block]
            pf = P.pipe_f
            dy[sq] = segment_flow_rate(qe, p[a], p[b], Te, pf[row, PF.diameter],
                                       pf[row, PF.length], pf[row, PF.roughness],
                                       air_viscosity(Te), R)
        else:
            opening = edge_opening(seg, e, t, y, P, u)
            if opening <= 0.0:
                q[e] = 0.0
                continue
            qe, Te = edge_flow(e, opening, p[a], T[a], p[b], T[b], P)
        q[e] = qe
        h = cp * Te * qe
        _deposit(a, -qe, -h, node_i, dy)
        _deposit(b, qe, h, node_i, dy)
    # the regulators' poppets: smooth motion, stiff contacts at their stops
    pop_i, pop_f = P.poppet_i, P.poppet_f
    for c in range(pop_i.shape[0]):
        sx = pop_i[c, QI.state]
        aux = pop_i[c, QI.aux]
        vel = y[sx + 1]
        F_set = pop_f[c, QF.F_set]
        setpoint = pop_i[c, QI.setpoint]
        if setpoint >= 0:
            # a proportional regulator: the commanded set point scales the set force
            F_set *= min(1.0, max(0.0, 0.5 * (y[P.spool_i[setpoint, OI.state]] + 1.0)))
        w.Fp[c] = poppet_force(p[pop_i[c, QI.outlet]], pop_f[c, QF.p0], pop_f[c, QF.A_diaphragm],
                               F_set, pop_f[c, QF.rate], y[sx], vel,
                               pop_f[c, QF.lift_max], pop_f[c, QF.k_stop], pop_f[c, QF.c_stop])
        F_damp = pop_f[c, QF.damping] * vel
        dy[sx] = vel
        dy[sx + 1] = (w.Fp[c] - F_damp) / pop_f[c, QF.mass]
        dy[aux] = F_damp * vel
        dy[aux + 1] = 0.0
    # the proportional valves' spools: a second-order response to the command
    for c in range(P.spool_i.shape[0]):
        sx = P.spool_i[c, OI.state]
        if sx < 0:
            continue
        u_cmd = command_of_opening(segment_opening(seg, P.spool_i[c, OI.command], t, u))
        dy[sx] = y[sx + 1]
        dy[sx + 1] = spool_acceleration(y[sx], y[sx + 1], u_cmd, P.spool_f[c, OF.omega],
                                        P.spool_f[c, OF.zeta])
    # the pistons: driving force and motion
    for c in range(body_i.shape[0]):
        na = body_i[c, BI.node_a]
        nb = body_i[c, BI.node_b]
        sx = body_i[c, BI.state]
        aux = body_i[c, BI.aux]
        p0 = body_f[c, BF.p0]
        # a single-acting cylinder's rod side breathes to the ambient
        pB = p[nb] if nb >= 0 else p0
        F_load = u.force[c] + spring_force(
            y[sx], body_f[c, BF.k_spring], body_f[c, BF.F_spring], body_f[c, BF.k_load],
            body_f[c, BF.s_load])
        if body_f[c, BF.bump_s_ret] > 0.0 or body_f[c, BF.bump_s_ext] > 0.0:
            # the elastic bumpers push against the motion into them (a load on the rod)
            F_load -= bumper_force(
                y[sx], y[sx + 1], body_f[c, BF.stroke], body_f[c, BF.bump_s_ret],
                body_f[c, BF.bump_k_ret], body_f[c, BF.bump_c_ret], body_f[c, BF.bump_s_ext],
                body_f[c, BF.bump_k_ext], body_f[c, BF.bump_c_ext])
        Fd[c] = driving_force(p[na], pB, p0, body_f[c, BF.A_cap], body_f[c, BF.A_ann],
                              body_f[c, BF.A_rod], F_load)
        if mode[c] != 0:
            v = y[sx + 1]
            F_fr = stribeck_friction(v, float(mode[c]), body_f[c, BF.F_c], body_f[c, BF.F_s],
                                     body_f[c, BF.v_s], body_f[c, BF.f_v])
            dy[sx] = v
            dy[sx + 1] = (Fd[c] - F_fr) / body_f[c, BF.mass]
            dy[aux] = F_fr * v
            # work against the load, the springs and the atmosphere on the rod
            # (and on the annulus of a single-acting cylinder)
            F_atm = p0 * body_f[c, BF.A_rod]
            if nb < 0:
                F_atm += p0 * body_f[c, BF.A_ann]
            dy[aux + 1] = (F_load + F_atm) * v
    # energy balance of every volume (needs dV/dt from the mechanics)
    for i in range(node_i.shape[0]):
        kind = node_i[i, NI.kind]
        if kind == RESERVOIR:
            continue
        dVdt = 0.0
        if kind == CHAMBER:
            c = node_i[i, NI.piston]
            if mode[c] != 0:
                dVdt = node_f[i, NF.side] * node_f[i, NF.area] * y[body_i[c, BI.state] + 1]
        s = node_i[i, NI.state]
        aux = node_i[i, NI.aux]
        h_net = dy[s + 1]
        thermal = node_i[i, NI.thermal]
        if thermal == ISOTHERMAL:
            # the wall holds the gas at its temperature: U follows the mass
            dU = cv * node_f[i, NF.T_wall] * dy[s]
            q_dot = dU - h_net + p[i] * dVdt
        else:
            q_dot = 0.0
            if thermal == WALL:
                q_dot = wall_heat_flow(node_f[i, NF.hA], node_f[i, NF.T_wall], T[i])
            dU = internal_energy_rate(h_net, p[i], dVdt, q_dot)
        dy[s + 1] = dU
        dy[aux] = q_dot
        dy[aux + 1] = p[i] * dVdt
    return ok


#: a piston within this fraction of the stroke from an end stop rests on it (0.4 nm for 0.4 m);
#: it absorbs round-off of the linear solves, nothing physical
STOP_TOLERANCE = 1e-9


@jitable
def on_stop(x: float, L: float) -> int:
    """-1 on the retracted stop, +1 on the extended stop, 0 in between."""
    if x <= STOP_TOLERANCE * L:
        return -1
    if x >= L * (1.0 - STOP_TOLERANCE):
        return 1
    return 0


@jitable
def event_values(y: np.ndarray, mode: np.ndarray, P: PlantArrays, Fd: np.ndarray,
                 g: np.ndarray) -> None:
    """Fill ``g`` (two per piston) with the event functions.

    An event fires when one of them turns positive.
    """
    body_i, body_f = P.piston_i, P.piston_f
    for c in range(body_i.shape[0]):
        sx = body_i[c, BI.state]
        x = y[sx]
        L = body_f[c, BF.stroke]
        Fs = body_f[c, BF.F_s]
        if mode[c] == 0:
            stop = on_stop(x, L)
            if stop < 0:
                g[2 * c] = Fd[c] - Fs
            elif stop > 0:
                g[2 * c] = -Fd[c] - Fs
            else:
                g[2 * c] = abs(Fd[c]) - Fs
            g[2 * c + 1] = -1.0
        else:
            s = float(mode[c])
            g[2 * c] = -s * y[sx + 1]
            g[2 * c + 1] = x - L if mode[c] > 0 else -x


@jitable
def rest_mode(y: np.ndarray, c: int, P: PlantArrays, Fd: np.ndarray) -> int:
    """Mode a piston at rest takes: the break-away direction, or 0 if it sticks."""
    stop = on_stop(y[P.piston_i[c, BI.state]], P.piston_f[c, BF.stroke])
    return breakaway_direction(Fd[c], P.piston_f[c, BF.F_s], stop < 0, stop > 0)


@jitable
def apply_event(c: int, kind: int, y: np.ndarray, mode: np.ndarray, P: PlantArrays,
                Fd: np.ndarray) -> float:
    """Apply the event map of piston ``c`` in place; returns the kinetic energy lost [J].

    * break-away: slide in the direction of the driving force (away from a stop);
    * velocity through zero: stop, then slide the other way if the force exceeds
      static friction, else stick;
    * end stop (perfectly inelastic): position at the stop, velocity zero, at rest
      unless the force pulls the piston off the stop at once.
    """
    sx = P.piston_i[c, BI.state]
    L = P.piston_f[c, BF.stroke]
    M = P.piston_f[c, BF.mass]
    lost = 0.0
    if kind == EV_STOP:
        v = y[sx + 1]
        lost = 0.5 * M * v * v
        y[sx] = L if mode[c] > 0 else 0.0
        y[sx + 1] = 0.0
        mode[c] = rest_mode(y, c, P, Fd)
        return lost
    if mode[c] == 0:
        # at the event the force sits at the threshold, so the strict test of
        # rest_mode may say "stick": the event itself says "slide", away from a stop
        new = rest_mode(y, c, P, Fd)
        if new == 0:
            stop = on_stop(y[sx], L)
            new = -stop if stop != 0 else (1 if Fd[c] > 0.0 else -1)
        mode[c] = new
        return lost
    v = y[sx + 1]
    lost = 0.5 * M * v * v
    y[sx + 1] = 0.0
    new = rest_mode(y, c, P, Fd)
    # continuing in the old direction from zero speed would stop again at once
    mode[c] = 0 if new == mode[c] else new
    return lost


@allocating
def signals_pass(t_out: np.ndarray, y_out: np.ndarray, mode_out: np.ndarray, P: PlantArrays,
                 u: Inputs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                     np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                     np.ndarray]:
    """Derived signals at every recorded row.

    Returns node pressures [Pa], temperatures [K], volumes [m^3], path flows
    [kg/s], piston driving forces [N], piston accelerations [m/s^2], path
    openings [-], poppet opening forces [N] and poppet accelerations [m/s^2], one
    row per record.
    """
    rows = t_out.size
    n_nodes = P.node_i.shape[0]
    n_edges = P.path_i.shape[0]
    n_cyl = P.piston_i.shape[0]
    n_pop = P.poppet_i.shape[0]
    PP = np.empty((rows, n_nodes))
    TT = np.empty((rows, n_nodes))
    VV = np.empty((rows, n_nodes))
    Q = np.empty((rows, n_edges))
    F = np.empty((rows, n_cyl))
    A = np.empty((rows, n_cyl))
    OPEN = np.empty((rows, n_edges))
    FP = np.empty((rows, n_pop))
    AP = np.empty((rows, n_pop))
    dy = np.empty(y_out.shape[1])
    w = new_work(P)
    signals_rows(t_out, y_out, mode_out, 0, rows, P, u, PP, TT, VV, Q, F, A, OPEN, FP, AP, dy,
                 w)
    return PP, TT, VV, Q, F, A, OPEN, FP, AP


@jitable
def signals_rows(t_out: np.ndarray, y_out: np.ndarray, mode_out: np.ndarray, r0: int, r1: int,
                 P: PlantArrays, u: Inputs, PP: np.ndarray, TT: np.ndarray, VV: np.ndarray,
                 Q: np.ndarray, F: np.ndarray, A: np.ndarray, OPEN: np.ndarray,
                 FP: np.ndarray, AP: np.ndarray, dy: np.ndarray, w: Work) -> None:
    """The signals of :func:`signals_pass` for the records ``r0`` to ``r1 - 1``, written into
    the given arrays (``dy`` and ``w`` are scratch)."""
    n_edges = P.path_i.shape[0]
    n_cyl = P.piston_i.shape[0]
    n_pop = P.poppet_i.shape[0]
    seg = 0
    for r in range(r0, r1):
        # a record at a segment boundary belongs to the segment it ends
        seg = segment_of(t_out[r], u.seg_t, seg)
        if seg > 0 and t_out[r] <= u.seg_t[seg] and r > 0 and t_out[r - 1] < t_out[r]:
            seg -= 1
        evaluate(seg, t_out[r], y_out[r], mode_out[r], P, u, dy, w)
        for i in range(w.p.size):
            PP[r, i] = w.p[i]
            TT[r, i] = w.T[i]
            VV[r, i] = w.V[i]
        for e in range(n_edges):
            Q[r, e] = w.q[e]
            OPEN[r, e] = edge_opening(seg, e, t_out[r], y_out[r], P, u)
        for c in range(n_cyl):
            F[r, c] = w.Fd[c]
            A[r, c] = dy[P.piston_i[c, BI.state] + 1]
        for c in range(n_pop):
            FP[r, c] = w.Fp[c]
            AP[r, c] = dy[P.poppet_i[c, QI.state] + 1]


@allocating
def signals_flat(t_out: np.ndarray, y_out: np.ndarray, mode_out: np.ndarray, gas: np.ndarray,
                 node_i: np.ndarray, node_f: np.ndarray, path_i: np.ndarray,
                 iso_f: np.ndarray, nozzle_f: np.ndarray, pipe_f: np.ndarray,
                 linear_f: np.ndarray,
                 piston_i: np.ndarray, piston_f: np.ndarray, poppet_i: np.ndarray,
                 poppet_f: np.ndarray, spear_i: np.ndarray, spear_f: np.ndarray,
                 spool_i: np.ndarray, spool_f: np.ndarray, seg_t: np.ndarray,
                 seg_open: np.ndarray, force: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                            np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`signals_pass` with flat arguments: the compiled entry point."""
    P = PlantArrays(gas, node_i, node_f, path_i, iso_f, nozzle_f, pipe_f, linear_f, piston_i,
                    piston_f, poppet_i, poppet_f, spear_i, spear_f, spool_i, spool_f)
    return signals_pass(t_out, y_out, mode_out, P, Inputs(seg_t, seg_open, force))


def friction_and_stop(
    x: np.ndarray, mode: np.ndarray, F: np.ndarray, a: np.ndarray, mass: float, stroke: float
) -> tuple[np.ndarray, np.ndarray]:
    """Split the force not accelerating the piston into friction and end-stop reaction [N].

    Sliding, it is all friction.  At rest in mid-stroke static friction holds the
    whole driving force.  At rest on a stop, a force pushing into the stop is the
    stop's; one pulling away (at most the static friction) is held by friction.
    Arrays over the records of one cylinder.
    """
    held = F - mass * a
    lower = (mode == 0) & (x <= STOP_TOLERANCE * stroke) & (F < 0.0)
    upper = (mode == 0) & (x >= stroke * (1.0 - STOP_TOLERANCE)) & (F > 0.0)
    on_a_stop = lower | upper
    return np.where(on_a_stop, 0.0, held), np.where(on_a_stop, held, 0.0)
