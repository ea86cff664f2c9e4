"""The analytic Jacobian of the kernel's right-hand side, assembled from the physics' partials.

Each law gives its partial derivatives beside it (:mod:`pneumo.physics`); this module chains
them as :func:`pneumo.solvers.kernel.evaluate` composes the laws: node pressures and
temperatures from the volumes' states (and a chamber's volume from its piston), the flow
of every path from the pressures, temperatures and its opening (poppet lift, spear,
spool), the rates of mass and energy, the forces on pistons and poppets.  Only the
entries the plant couples are written: a path touches the rows of its two nodes and the
columns of its two nodes and of what drives its opening, a body its own two rows.

``J`` is the dense ``n x n`` array the integrator factors; columns past ``n_dyn`` (the
bookkeeping states) stay zero, as nothing depends on them.  Scratch: ``D`` has at least
six rows of ``n`` entries (the integrator's stage array): rows 0-4 hold each node's
sensitivities, row 5 the gradient of one path's flow.
"""

from __future__ import annotations

import numpy as np

from pneumo._jit import jitable
from pneumo.circuit.layout import (
    CHAMBER,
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
from pneumo.physics.cushion import (
    bumper_force,
    bumper_force_partials,
    spear_opening,
    spear_opening_slope,
)
from pneumo.physics.fanno import fanno_pipe_flow
from pneumo.physics.flow import LAW_ISO6358, LAW_LINEAR, LAW_PIPE, restriction_flow_partials
from pneumo.physics.gas import (
    pressure_from_energy,
    pressure_from_energy_partials,
    temperature_from_energy,
    temperature_from_energy_partials,
    wall_heat_flow_slope,
)
from pneumo.physics.lines import air_viscosity, air_viscosity_log_slope, linear_mass_flow_partials
from pneumo.physics.mechanics import (
    poppet_force_partials,
    spring_force,
    spring_force_slope,
    stribeck_friction,
    stribeck_friction_slope,
)
from pneumo.physics.pipe_partials import (
    fanno_pipe_flow_partials,
    isothermal_pipe_flow_partials,
    segment_flow_rate_partials,
)
from pneumo.physics.pipeflow import isothermal_pipe_flow
from pneumo.physics.spool import spool_opening, spool_opening_slope
from pneumo.solvers.kernel import GF, Work, evaluate, segment_opening

NI, NF, PI = NODE.i, NODE.f, PATH.i
IF, PF, LF = ISO6358.f, PIPE.f, LINEAR.f
BI, BF, QI, QF = PISTON.i, PISTON.f, POPPET.i, POPPET.f
SI, SF = SPEAR.i, SPEAR.f
OI, OF = SPOOL.i, SPOOL.f
ZF = NOZZLE.f

# rows of the scratch array D: a node's dp/dm, dp/dU, dp/dx (x of the piston bounding a
# chamber), dT/dm, dT/dU; then the gradient of one path's flow
D_PM, D_PU, D_PX, D_TM, D_TU, D_GRAD = 0, 1, 2, 3, 4, 5


@jitable
def _add_pressure(row: np.ndarray, c: float, i: int, P: PlantArrays, D: np.ndarray) -> None:
    """Add ``c`` times node ``i``'s pressure gradient to ``row`` (a reservoir has none)."""
    if c == 0.0 or P.node_i[i, NI.kind] == RESERVOIR:
        return
    s = P.node_i[i, NI.state]
    row[s] += c * D[D_PM, i]
    row[s + 1] += c * D[D_PU, i]
    if P.node_i[i, NI.kind] == CHAMBER:
        row[P.piston_i[P.node_i[i, NI.piston], BI.state]] += c * D[D_PX, i]


@jitable
def _add_temperature(row: np.ndarray, c: float, i: int, P: PlantArrays, D: np.ndarray) -> None:
    """Add ``c`` times node ``i``'s temperature gradient to ``row``."""
    if c == 0.0 or P.node_i[i, NI.kind] == RESERVOIR:
        return
    s = P.node_i[i, NI.state]
    row[s] += c * D[D_TM, i]
    row[s + 1] += c * D[D_TU, i]


@jitable
def _node_states(y: np.ndarray, P: PlantArrays, w: Work, D: np.ndarray) -> None:
    """Every node's pressure, temperature and volume into ``w``, their gradients into ``D``."""
    gas, node_i, node_f = P.gas, P.node_i, P.node_f
    R = gas[GF.R]
    k = gas[GF.k]
    cv = R / (k - 1.0)
    for i in range(node_i.shape[0]):
        for r in range(D_GRAD):
            D[r, i] = 0.0
        kind = node_i[i, NI.kind]
        if kind == RESERVOIR:
            w.p[i] = node_f[i, NF.p]
            w.T[i] = node_f[i, NF.T]
            w.V[i] = 0.0
            continue
        dV_dx = 0.0
        if kind == CHAMBER:
            c = node_i[i, NI.piston]
            x = y[P.piston_i[c, BI.state]]
            if node_f[i, NF.side] > 0.0:
                w.V[i] = node_f[i, NF.V0] + node_f[i, NF.area] * x
                dV_dx = node_f[i, NF.area]
            else:
                w.V[i] = node_f[i, NF.V0] + node_f[i, NF.area] * (P.piston_f[c, BF.stroke] - x)
                dV_dx = -node_f[i, NF.area]
        else:
            w.V[i] = node_f[i, NF.V0]
        s = node_i[i, NI.state]
        m = y[s]
        U = y[s + 1]
        V = w.V[i]
        if m <= 0.0 or U <= 0.0 or V <= 0.0:
            # evaluate() refuses this state: the step fails whatever the Jacobian
            w.p[i] = 1.0
            w.T[i] = 1.0
            continue
        if node_i[i, NI.thermal] == ISOTHERMAL:
            w.T[i] = node_f[i, NF.T_wall]
            w.p[i] = m * R * w.T[i] / V
            D[D_PM, i] = R * w.T[i] / V
            D[D_PX, i] = -w.p[i] / V * dV_dx
        else:
            w.p[i] = pressure_from_energy(U, V, k)
            w.T[i] = temperature_from_energy(U, m, cv)
            dp_dU, dp_dV = pressure_from_energy_partials(U, V, k)
            D[D_PU, i] = dp_dU
            D[D_PX, i] = dp_dV * dV_dx
            dT_dU, dT_dm = temperature_from_energy_partials(U, m, cv)
            D[D_TU, i] = dT_dU
            D[D_TM, i] = dT_dm


@jitable
def opening_partials(seg: int, e: int, t: float, y: np.ndarray, P: PlantArrays, u: Inputs
                     ) -> tuple[float, float, float, float, float]:
    """Opening of path ``e`` (:func:`pneumo.solvers.kernel.edge_opening`) and its derivatives
    by time [1/s], by its poppet's lift [1/m], by its spear's piston position [1/m] and by
    its spool's position [-] (0 for what the path does not have)."""
    t0 = u.seg_t[seg]
    t1 = u.seg_t[seg + 1]
    base = segment_opening(seg, e, t, u)
    d_base = 0.0
    if t1 > t0:
        d_base = (u.seg_open[seg, e, 1] - u.seg_open[seg, e, 0]) / (t1 - t0)
    f_pop, d_pop = 1.0, 0.0
    poppet = P.path_i[e, PI.driver]
    if poppet >= 0:
        full = P.nozzle_f[P.path_i[e, PI.block], ZF.full_lift]
        fraction = y[P.poppet_i[poppet, QI.state]] / full
        f_pop = min(1.0, max(0.0, fraction))
        d_pop = 1.0 / full if 0.0 < fraction < 1.0 else 0.0
    f_spear, d_spear = 1.0, 0.0
    spear = P.path_i[e, PI.spear]
    if spear >= 0:
        x = y[P.piston_i[P.spear_i[spear, SI.piston], BI.state]]
        x_open, x_shut = P.spear_f[spear, SF.x_open], P.spear_f[spear, SF.x_shut]
        f_spear = spear_opening(x, x_open, x_shut)
        d_spear = spear_opening_slope(x, x_open, x_shut)
    f_spool, d_spool = 1.0, 0.0
    spool = P.path_i[e, PI.spool]
    if spool >= 0:
        side = float(P.path_i[e, PI.spool_side])
        s = y[P.spool_i[spool, OI.state]]
        overlap, leak = P.spool_f[spool, OF.overlap], P.spool_f[spool, OF.leak]
        f_spool = spool_opening(s, side, overlap, leak)
        d_spool = spool_opening_slope(s, side, overlap, leak)
    opening = base * f_pop * f_spear * f_spool
    return (opening, d_base * f_pop * f_spear * f_spool, base * d_pop * f_spear * f_spool,
            base * f_pop * d_spear * f_spool, base * f_pop * f_spear * d_spool)


@jitable
def edge_flow_partials(e: int, opening: float, pa: float, Ta: float, pb: float, Tb: float,
                       P: PlantArrays) -> tuple[float, float, float, float, float, float]:
    """:func:`pneumo.solvers.kernel.edge_flow` and its derivatives by pa, Ta, pb, Tb.

    Returns the flow a to b [kg/s], the temperature it carries [K] and dq/dpa
    [kg/(s Pa)], dq/dTa [kg/(s K)], dq/dpb, dq/dTb; every law is proportional to the
    opening, so dq/d(opening) is q / opening.
    """
    if P.path_i[e, PI.one_way] == 1 and pa <= pb:
        return 0.0, Ta, 0.0, 0.0, 0.0, 0.0
    law = P.path_i[e, PI.law]
    row = P.path_i[e, PI.block]
    gas = P.gas
    if law in (LAW_PIPE, LAW_LINEAR):
        up, T_up, down, sign = pa, Ta, pb, 1.0
        if pa < pb:
            up, T_up, down, sign = pb, Tb, pa, -1.0
        d_T = 0.0
        if law == LAW_PIPE:
            pf = P.pipe_f
            mu = air_viscosity(T_up)
            if pf[row, PF.adiabatic] > 0.5:
                q = fanno_pipe_flow(up, down, T_up, pf[row, PF.diameter], pf[row, PF.length],
                                    pf[row, PF.roughness], mu, gas[GF.k], gas[GF.R])
                d_up, d_down, d_T, d_mu = fanno_pipe_flow_partials(
                    q, up, down, T_up, pf[row, PF.diameter], pf[row, PF.length],
                    pf[row, PF.roughness], mu, gas[GF.k], gas[GF.R])
            else:
                q = isothermal_pipe_flow(up, down, T_up, pf[row, PF.diameter],
                                         pf[row, PF.length], pf[row, PF.roughness], mu,
                                         gas[GF.R])
                d_up, d_down, d_T, d_mu = isothermal_pipe_flow_partials(
                    q, up, down, T_up, pf[row, PF.diameter], pf[row, PF.length],
                    pf[row, PF.roughness], mu, gas[GF.R])
            d_T += d_mu * mu * air_viscosity_log_slope(T_up)
        else:
            q, d_up, d_down = linear_mass_flow_partials(up, down, P.linear_f[row, LF.gain],
                                                        P.linear_f[row, LF.dpc])
        c = sign * opening
        if sign > 0.0:
            return c * q, T_up, c * d_up, c * d_T, c * d_down, 0.0
        return c * q, T_up, c * d_down, 0.0, c * d_up, c * d_T
    if law == LAW_ISO6358:
        ci = P.iso_f
        return restriction_flow_partials(
            law, pa, Ta, pb, Tb, opening * ci[row, IF.C], ci[row, IF.b], ci[row, IF.m],
            ci[row, IF.dpc], 0.0, gas[GF.rho0], gas[GF.T0], ci[row, IF.b_lam], gas[GF.k],
            gas[GF.R])
    z = P.nozzle_f
    return restriction_flow_partials(
        law, pa, Ta, pb, Tb, 0.0, 0.0, 0.5, 0.0, opening * z[row, ZF.area], gas[GF.rho0],
        gas[GF.T0], z[row, ZF.b_lam], gas[GF.k], gas[GF.R])


@jitable
def _deposit_rows(node: int, sign: float, q: float, Te: float, up: int, J: np.ndarray,
                  g: np.ndarray, n_dyn: int, cp: float, P: PlantArrays, D: np.ndarray
                  ) -> None:
    """Add the gradients of a path's mass and enthalpy flow into ``node`` (``sign`` +1 for
    its side b, -1 for its side a) to the node's rows: its mass and energy, or a
    reservoir's delivered mass and enthalpy (booked with the opposite sign)."""
    node_i = P.node_i
    if node_i[node, NI.kind] == RESERVOIR:
        r_m = node_i[node, NI.aux]
        sign = -sign
    else:
        r_m = node_i[node, NI.state]
    r_h = r_m + 1
    c_h = sign * cp * Te
    for j in range(n_dyn):
        gj = g[j]
        if gj != 0.0:
            J[r_m, j] += sign * gj
            J[r_h, j] += c_h * gj
    # the enthalpy carries the upstream temperature: h = cp T_up q
    _add_temperature(J[r_h], sign * cp * q, up, P, D)


@jitable
def _deposit_rate(node: int, sign: float, dq: float, Te: float, fx: np.ndarray, cp: float,
                  P: PlantArrays) -> None:
    """The time derivative of a path's flow, into ``node``'s rows of ``fx``."""
    node_i = P.node_i
    if node_i[node, NI.kind] == RESERVOIR:
        r = node_i[node, NI.aux]
        sign = -sign
    else:
        r = node_i[node, NI.state]
    fx[r] += sign * dq
    fx[r + 1] += sign * cp * Te * dq


@jitable
def jacobian(seg: int, t: float, y: np.ndarray, mode: np.ndarray, P: PlantArrays, u: Inputs,
             w: Work, J: np.ndarray, fx: np.ndarray, D: np.ndarray, n_dyn: int) -> None:
    """Fill ``J`` with df/dy over the dynamic columns and ``fx`` with df/dt, analytically.

    The same equations as :func:`pneumo.solvers.kernel.evaluate` in segment ``seg``
    with the modes ``mode``; ``w`` and ``D`` are scratch (see the module's docstring).
    """
    n = y.size
    gas, node_i, node_f, body_i, body_f = P.gas, P.node_i, P.node_f, P.piston_i, P.piston_f
    R = gas[GF.R]
    k = gas[GF.k]
    cv = R / (k - 1.0)
    cp = cv + R
    for i in range(n):
        fx[i] = 0.0
        for j in range(n_dyn):
            J[i, j] = 0.0
    _node_states(y, P, w, D)
    p, T = w.p, w.T
    g = D[D_GRAD]
    # the paths: mass and enthalpy flows between their nodes
    for e in range(P.path_i.shape[0]):
        a = P.path_i[e, PI.a]
        b = P.path_i[e, PI.b]
        sq = P.path_i[e, PI.state]
        if sq >= 0:
            qe = y[sq]
            up = a if qe >= 0.0 else b
            Te = T[up]
            row = P.path_i[e, PI.block]
            pf = P.pipe_f
            mu = air_viscosity(Te)
            _, d_q, d_pa, d_pb, d_T, d_mu = segment_flow_rate_partials(
                qe, p[a], p[b], Te, pf[row, PF.diameter], pf[row, PF.length],
                pf[row, PF.roughness], mu, R)
            J[sq, sq] += d_q
            _add_pressure(J[sq], d_pa, a, P, D)
            _add_pressure(J[sq], d_pb, b, P, D)
            _add_temperature(J[sq], d_T + d_mu * mu * air_viscosity_log_slope(Te), up, P, D)
            for j in range(n_dyn):
                g[j] = 0.0
            g[sq] = 1.0
            _deposit_rows(a, -1.0, qe, Te, up, J, g, n_dyn, cp, P, D)
            _deposit_rows(b, 1.0, qe, Te, up, J, g, n_dyn, cp, P, D)
            continue
        opening, do_dt, do_pop, do_spear, do_spool = opening_partials(seg, e, t, y, P, u)
        if opening <= 0.0:
            continue
        qe, Te, d_pa, d_Ta, d_pb, d_Tb = edge_flow_partials(e, opening, p[a], T[a], p[b],
                                                           T[b], P)
        if qe == 0.0 and d_pa == 0.0 and d_pb == 0.0:
            continue
        up = a if p[a] >= p[b] else b
        for j in range(n_dyn):
            g[j] = 0.0
        _add_pressure(g, d_pa, a, P, D)
        _add_temperature(g, d_Ta, a, P, D)
        _add_pressure(g, d_pb, b, P, D)
        _add_temperature(g, d_Tb, b, P, D)
        dq_do = qe / opening
        poppet = P.path_i[e, PI.driver]
        if poppet >= 0:
            g[P.poppet_i[poppet, QI.state]] += dq_do * do_pop
        spear = P.path_i[e, PI.spear]
        if spear >= 0:
            g[body_i[P.spear_i[spear, SI.piston], BI.state]] += dq_do * do_spear
        spool = P.path_i[e, PI.spool]
        if spool >= 0:
            g[P.spool_i[spool, OI.state]] += dq_do * do_spool
        _deposit_rows(a, -1.0, qe, Te, up, J, g, n_dyn, cp, P, D)
        _deposit_rows(b, 1.0, qe, Te, up, J, g, n_dyn, cp, P, D)
        if do_dt != 0.0:
            _deposit_rate(a, -1.0, dq_do * do_dt, Te, fx, cp, P)
            _deposit_rate(b, 1.0, dq_do * do_dt, Te, fx, cp, P)
    # the regulators' poppets
    pop_i, pop_f = P.poppet_i, P.poppet_f
    for c in range(pop_i.shape[0]):
        sx = pop_i[c, QI.state]
        aux = pop_i[c, QI.aux]
        vel = y[sx + 1]
        mass = pop_f[c, QF.mass]
        damping = pop_f[c, QF.damping]
        dF_dp, dF_dy, dF_dw = poppet_force_partials(
            y[sx], vel, pop_f[c, QF.lift_max], pop_f[c, QF.rate], pop_f[c, QF.A_diaphragm],
            pop_f[c, QF.k_stop], pop_f[c, QF.c_stop])
        J[sx, sx + 1] += 1.0
        _add_pressure(J[sx + 1], dF_dp / mass, pop_i[c, QI.outlet], P, D)
        J[sx + 1, sx] += dF_dy / mass
        J[sx + 1, sx + 1] += (dF_dw - damping) / mass
        setpoint = pop_i[c, QI.setpoint]
        if setpoint >= 0:
            s_col = P.spool_i[setpoint, OI.state]
            scale = 0.5 * (y[s_col] + 1.0)
            if 0.0 < scale < 1.0:
                J[sx + 1, s_col] += 0.5 * pop_f[c, QF.F_set] / mass
        J[aux, sx + 1] += 2.0 * damping * vel
    # the proportional valves' spools
    for c in range(P.spool_i.shape[0]):
        sx = P.spool_i[c, OI.state]
        if sx < 0:
            continue
        omega = P.spool_f[c, OF.omega]
        J[sx, sx + 1] += 1.0
        J[sx + 1, sx] -= omega * omega
        J[sx + 1, sx + 1] -= 2.0 * P.spool_f[c, OF.zeta] * omega
        channel = P.spool_i[c, OI.command]
        o = segment_opening(seg, channel, t, u)
        t0 = u.seg_t[seg]
        t1 = u.seg_t[seg + 1]
        if t1 > t0 and -1.0 < 2.0 * o - 1.0 < 1.0:
            do_dt = (u.seg_open[seg, channel, 1] - u.seg_open[seg, channel, 0]) / (t1 - t0)
            fx[sx + 1] += omega * omega * 2.0 * do_dt
    # the pistons, while they slide (at rest nothing moves)
    for c in range(body_i.shape[0]):
        if mode[c] == 0:
            continue
        na = body_i[c, BI.node_a]
        nb = body_i[c, BI.node_b]
        sx = body_i[c, BI.state]
        aux = body_i[c, BI.aux]
        x = y[sx]
        v = y[sx + 1]
        M = body_f[c, BF.mass]
        F_load = u.force[c] + spring_force(x, body_f[c, BF.k_spring], body_f[c, BF.F_spring],
                                           body_f[c, BF.k_load], body_f[c, BF.s_load])
        dL_dx = spring_force_slope(x, body_f[c, BF.k_spring], body_f[c, BF.k_load],
                                   body_f[c, BF.s_load])
        dL_dv = 0.0
        if body_f[c, BF.bump_s_ret] > 0.0 or body_f[c, BF.bump_s_ext] > 0.0:
            stroke = body_f[c, BF.stroke]
            s_ret, k_ret, c_ret = (body_f[c, BF.bump_s_ret], body_f[c, BF.bump_k_ret],
                                   body_f[c, BF.bump_c_ret])
            s_ext, k_ext, c_ext = (body_f[c, BF.bump_s_ext], body_f[c, BF.bump_k_ext],
                                   body_f[c, BF.bump_c_ext])
            F_load -= bumper_force(x, v, stroke, s_ret, k_ret, c_ret, s_ext, k_ext, c_ext)
            db_dx, db_dv = bumper_force_partials(x, v, stroke, s_ret, k_ret, c_ret, s_ext,
                                                 k_ext, c_ext)
            dL_dx -= db_dx
            dL_dv -= db_dv
        direction = float(mode[c])
        F_fr = stribeck_friction(v, direction, body_f[c, BF.F_c], body_f[c, BF.F_s],
                                 body_f[c, BF.v_s], body_f[c, BF.f_v])
        dfr_dv = stribeck_friction_slope(v, direction, body_f[c, BF.F_c], body_f[c, BF.F_s],
                                         body_f[c, BF.v_s], body_f[c, BF.f_v])
        J[sx, sx + 1] += 1.0
        _add_pressure(J[sx + 1], body_f[c, BF.A_cap] / M, na, P, D)
        if nb >= 0:
            _add_pressure(J[sx + 1], -body_f[c, BF.A_ann] / M, nb, P, D)
        J[sx + 1, sx] -= dL_dx / M
        J[sx + 1, sx + 1] -= (dL_dv + dfr_dv) / M
        J[aux, sx + 1] += dfr_dv * v + F_fr
        F_atm = body_f[c, BF.p0] * body_f[c, BF.A_rod]
        if nb < 0:
            F_atm += body_f[c, BF.p0] * body_f[c, BF.A_ann]
        J[aux + 1, sx] += dL_dx * v
        J[aux + 1, sx + 1] += dL_dv * v + F_load + F_atm
    # energy balance of every volume
    for i in range(node_i.shape[0]):
        kind = node_i[i, NI.kind]
        if kind == RESERVOIR:
            continue
        s = node_i[i, NI.state]
        aux = node_i[i, NI.aux]
        dVdt = 0.0
        dVdt_dv = 0.0
        v_col = -1
        if kind == CHAMBER:
            c = node_i[i, NI.piston]
            if mode[c] != 0:
                v_col = body_i[c, BI.state] + 1
                dVdt_dv = node_f[i, NF.side] * node_f[i, NF.area]
                dVdt = dVdt_dv * y[v_col]
        # the gradient of the work rate p dV/dt goes to the second bookkeeping row
        _add_pressure(J[aux + 1], dVdt, i, P, D)
        if v_col >= 0:
            J[aux + 1, v_col] += p[i] * dVdt_dv
        thermal = node_i[i, NI.thermal]
        if thermal == ISOTHERMAL:
            # dU = cv T_w dm; the heat is what the first law needs: dU - h_net + p dV/dt
            c_U = cv * node_f[i, NF.T_wall]
            for j in range(n_dyn):
                dU = c_U * J[s, j]
                J[aux, j] = dU - J[s + 1, j] + J[aux + 1, j]
                J[s + 1, j] = dU
            dU_t = c_U * fx[s]
            fx[aux] = dU_t - fx[s + 1]
            fx[s + 1] = dU_t
        else:
            if thermal == WALL:
                _add_temperature(J[aux], wall_heat_flow_slope(node_f[i, NF.hA]), i, P, D)
            for j in range(n_dyn):
                J[s + 1, j] += J[aux, j] - J[aux + 1, j]


def finite_difference_jacobian(seg: int, t: float, y: np.ndarray, mode: np.ndarray,
                               P: PlantArrays, u: Inputs, n_dyn: int, scale: np.ndarray,
                               side: int = 0, rel: float = 1e-7
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Finite-difference df/dy over the dynamic columns and df/dt, by
    :func:`pneumo.solvers.kernel.evaluate` in plain Python: the check of :func:`jacobian`.

    Central differences with ``side`` 0, forward with +1, backward with -1 (at a kink of
    the equations, such as equal pressures across a path whose sides differ in
    temperature, the analytic Jacobian is one of the one-sided slopes).  The step of
    state j is ``rel`` times its magnitude, at least ``rel`` times a millionth of its ``scale``
    (a state near zero, such as a lift just off its seat).
    """
    from pneumo.solvers.kernel import new_work

    n = y.size
    w = new_work(P)
    f_up = np.empty(n)
    f_down = np.empty(n)
    J = np.zeros((n, n))
    yy = y.astype(float).copy()
    lo = -1.0 if side <= 0 else 0.0
    hi = 1.0 if side >= 0 else 0.0
    for j in range(n_dyn):
        h = rel * max(abs(y[j]), 1e-6 * scale[j])
        yy[j] = y[j] + hi * h
        evaluate(seg, t, yy, mode, P, u, f_up, w)
        yy[j] = y[j] + lo * h
        evaluate(seg, t, yy, mode, P, u, f_down, w)
        yy[j] = y[j]
        J[:, j] = (f_up - f_down) / ((hi - lo) * h)
    dt = rel * max(abs(t), 1e-3)
    evaluate(seg, t + hi * dt, yy, mode, P, u, f_up, w)
    evaluate(seg, t + lo * dt, yy, mode, P, u, f_down, w)
    return J, (f_up - f_down) / ((hi - lo) * dt)
