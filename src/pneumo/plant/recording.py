"""Turns a solution of a network into named signals with units, and says who plays which role.

Every state and every intermediate a user wants to scope: pressures,
temperatures, masses, densities and sound speeds of every volume; mass flow,
volume flows and gas speed of every restriction; each term of every piston's
force balance, its friction, spring and end-stop forces and power; the
regulator's lift; the air consumed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.network import Network
from pneumo.components.base import Schedule
from pneumo.components.regulator import Regulator
from pneumo.components.sources import Bottle, Source, Tank
from pneumo.io.scenario import Scenario
from pneumo.physics.constants import RHO_ANR
from pneumo.physics.cushion import bumper_force
from pneumo.physics.flow import LAW_ISO6358, LAW_LINEAR, LAW_NOZZLE, LAW_PIPE, LAW_SEED
from pneumo.physics.mechanics import spring_force
from pneumo.results.result import Command, Event, Result, Signal
from pneumo.solvers.base import RawSolution
from pneumo.solvers.kernel import (
    EV_PRIMARY,
    EV_STOP,
    EVL_CYL,
    EVL_KIND,
    EVL_LOST,
    EVL_NEW,
    EVL_OLD,
    EVL_T,
    friction_and_stop,
)

_EVENT_KINDS = {EV_PRIMARY: "motion", EV_STOP: "end_stop"}


class _Signals:
    def __init__(self) -> None:
        self.table: dict[str, Signal] = {}

    def add(self, name: str, unit: str, values: np.ndarray, text: str) -> None:
        self.table[name] = Signal(name, unit, np.ascontiguousarray(values, dtype=float), text)


def _throat_area(net: Network, e: int, opening: np.ndarray) -> np.ndarray:
    """Effective flow area of restriction ``e`` [m^2] (ISO 6358: the nozzle of equal
    choked flow, S = C rho0 sqrt(R T0) / (sqrt(k) (2/(k+1))^((k+1)/(2(k-1)))))."""
    R, k, rho0, T0 = (float(v) for v in net.gas)
    law = int(net.edge_i[e, nw.EI_LAW])
    row = int(net.edge_i[e, nw.EI_BLOCK])
    if law == LAW_ISO6358:
        psi = math.sqrt(k) * (2.0 / (k + 1.0)) ** ((k + 1.0) / (2.0 * (k - 1.0)))
        return opening * net.iso_f[row, nw.IF_C] * rho0 * math.sqrt(R * T0) / psi
    if law in (LAW_NOZZLE, LAW_SEED):
        return opening * net.nozzle_f[row, nw.NZ_AREA]
    if law == LAW_PIPE:
        return np.full_like(opening, 0.25 * math.pi * net.pipe_f[row, nw.PF_DIAM] ** 2)
    return np.zeros_like(opening)  # a linearised resistance has no geometry


def record(scenario: Scenario, net: Network, raw: RawSolution,
           signals: tuple[np.ndarray, ...], schedules: dict[str, Schedule], solver: str,
           elapsed: float, F_load: np.ndarray | None = None) -> Result:
    """The :class:`Result` of a run: every signal named, with its unit and meaning.

    ``F_load`` is the external force on every piston at every record [N] (default: the
    loads' own forces throughout).
    """
    P, T, V, Q, F, A, OPEN, FP, AP = signals
    if F_load is None:
        F_load = np.tile(net.force, (raw.t.size, 1))
    R, k = float(net.gas[nw.G_R]), float(net.gas[nw.G_K])
    out = _Signals()
    add = out.add
    roles: dict[str, str] = {}
    pistons = list(range(net.cyl_i.shape[0]))
    # the moving bodies in the order the components added them (their states' order)
    bodies = sorted([(int(net.cyl_i[c, nw.CI_STATE]), True, c) for c in pistons]
                    + [(int(net.poppet_i[c, nw.QI_STATE]), False, c)
                       for c in range(net.poppet_i.shape[0])])
    for _, is_piston, c in bodies:
        if is_piston:
            _piston_signals(out, net, raw, P, F, A, F_load, c)
        else:
            _poppet_signals(out, net, raw, FP, AP, c)
            roles.setdefault("lift", f"{net.poppet_names[c]}.lift")
    for c in range(net.spool_i.shape[0]):
        if int(net.spool_i[c, nw.OI_STATE]) >= 0:
            _spool_signals(out, net, raw, OPEN, c)
    if pistons:
        first = net.cyl_names[pistons[0]]
        roles.update(actuator=first, x=f"{first}.x", v=f"{first}.v", a=f"{first}.a",
                     mode=f"{first}.mode", F_drive=f"{first}.F_drive")
        roles.update(_cushion_signals(out, net, raw, pistons[0]))
    comps = scenario.components
    consumers = {n for n, c in comps.items() if isinstance(c, Source)}
    consumers |= {n for n, c in comps.items()
                  if isinstance(c, Regulator) and c.params.mode == "fixed"}
    bottles = {n for n, c in comps.items() if isinstance(c, Bottle)}
    tanks = [n for n, c in comps.items() if isinstance(c, Tank)]
    regulators = [n for n, c in comps.items() if isinstance(c, Regulator)]
    air = np.zeros(raw.t.size)
    counted = False
    for i, name in enumerate(net.node_names):
        kind = int(net.node_i[i, nw.NI_KIND])
        aux = int(net.node_i[i, nw.NI_AUX])
        if kind == nw.RESERVOIR:
            add(f"{name}.p", "Pa", P[:, i], "absolute pressure (held fixed)")
            add(f"{name}.T", "K", T[:, i], "gas temperature (held fixed)")
            if regulators and name == regulators[0]:
                roles["p_regulator"] = f"{name}.p"
            add(f"{name}.m_delivered", "kg", raw.y[:, aux], "air mass delivered into the circuit")
            add(f"{name}.H_delivered", "J", raw.y[:, aux + 1], "enthalpy delivered")
            if name in consumers:
                air += raw.y[:, aux]
                counted = True
            continue
        s = int(net.node_i[i, nw.NI_STATE])
        m = raw.y[:, s]
        add(f"{name}.p", "Pa", P[:, i], "absolute pressure")
        add(f"{name}.T", "K", T[:, i], "gas temperature")
        add(f"{name}.m", "kg", m, "gas mass")
        add(f"{name}.V", "m^3", V[:, i], "volume")
        add(f"{name}.rho", "kg/m^3", m / V[:, i], "gas density")
        add(f"{name}.c", "m/s", np.sqrt(k * R * T[:, i]), "speed of sound")
        add(f"{name}.U", "J", raw.y[:, s + 1], "internal energy")
        add(f"{name}.Q_in", "J", raw.y[:, aux], "heat received from the wall")
        add(f"{name}.W_out", "J", raw.y[:, aux + 1], "work done by the gas (p dV)")
        if name in bottles:
            add(f"{name}.m_delivered", "kg", m[0] - m, "air mass delivered by the bottle")
            air += m[0] - m
            counted = True
        if kind == nw.CHAMBER and pistons and int(net.node_i[i, nw.NI_CYL]) == pistons[0]:
            side = "A" if net.node_f[i, nw.NF_SIDE] > 0 else "B"
            roles[f"p{side}"] = f"{name}.p"
            roles[f"T{side}"] = f"{name}.T"
        if tanks and name == tanks[0]:
            roles.update(p_tank=f"{name}.p", T_tank=f"{name}.T")
        if regulators and name == regulators[0]:
            roles["p_regulator"] = f"{name}.p"
    _edge_signals(out, net, P, T, Q, OPEN)
    if counted:
        add("air.consumed", "kg", air, "air delivered by the sources and bottles")
        add("air.consumed_nl", "NL", air / RHO_ANR * 1e3,
            "air delivered, normal litres (ISO 8778, 1.185 kg/m^3)")
        roles["air_kg"] = "air.consumed"
    events = [
        Event(float(r[EVL_T]), net.cyl_names[int(r[EVL_CYL])], _EVENT_KINDS[int(r[EVL_KIND])],
              int(r[EVL_OLD]), int(r[EVL_NEW]), float(r[EVL_LOST]))
        for r in raw.events
    ]
    info = {"scenario": scenario.info.name, "solver": solver, "elapsed_s": elapsed, **raw.stats}
    return Result(t=np.ascontiguousarray(raw.t), signals=out.table, events=events, roles=roles,
                  info=info, commands=_commands(schedules))


def _commands(schedules: dict[str, Schedule]) -> list[Command]:
    items: Iterable[Command] = (
        cmd for name, s in schedules.items()
        for cmd in [Command(0.0, name, s.initial)]
        + [Command(sw.t, name, sw.position) for sw in s.switch]
    )
    return sorted(items, key=lambda c: c.t)


def _piston_signals(out: _Signals, net: Network, raw: RawSolution, P: np.ndarray,
                    F: np.ndarray, A: np.ndarray, F_load: np.ndarray, c: int) -> None:
    add = out.add
    name = net.cyl_names[c]
    f = net.cyl_f[c]
    sx = int(net.cyl_i[c, nw.CI_STATE])
    x, v = raw.y[:, sx], raw.y[:, sx + 1]
    add(f"{name}.x", "m", x, "piston position (0 = retracted)")
    add(f"{name}.v", "m/s", v, "piston velocity")
    add(f"{name}.a", "m/s^2", A[:, c], "piston acceleration")
    na, nb = int(net.cyl_i[c, nw.CI_NODE_A]), int(net.cyl_i[c, nw.CI_NODE_B])
    p0 = float(f[nw.CF_P0])
    pB = P[:, nb] if nb >= 0 else np.full_like(x, p0)
    add(f"{name}.F_pA", "N", P[:, na] * f[nw.CF_ACAP], "force of chamber A on the piston, pA A_D")
    add(f"{name}.F_pB", "N", pB * f[nw.CF_AANN],
        "force of chamber B (or the vented rod side) on the piston, pB A_d")
    add(f"{name}.F_atm", "N", np.full_like(x, p0 * f[nw.CF_AROD]),
        "atmosphere on the rod end, p0 A_rod (the seed's correction)")
    springs = spring_force(x, float(f[nw.CF_K_SPRING]), float(f[nw.CF_F_SPRING]),
                           float(f[nw.CF_K_LOAD]), float(f[nw.CF_S_LOAD]))
    add(f"{name}.F_spring", "N", springs, "return and load spring force, against extension")
    add(f"{name}.F_load", "N", F_load[:, c],
        "external load force, against extension")
    add(f"{name}.F_drive", "N", F[:, c], "pressure, spring and load force except friction")
    F_fr, F_stop = friction_and_stop(x, raw.mode[:, c], F[:, c], A[:, c], float(f[nw.CF_MASS]),
                                     float(f[nw.CF_STROKE]))
    add(f"{name}.F_friction", "N", F_fr, "friction force, positive against extension")
    add(f"{name}.F_stop", "N", F_stop, "end-stop reaction, positive against extension")
    add(f"{name}.F_net", "N", F[:, c] - F_fr - F_stop, "net force accelerating the mass")
    add(f"{name}.P_mech", "W", F[:, c] * v, "mechanical power of the driving force")
    add(f"{name}.mode", "-", raw.mode[:, c].astype(float),
        "0 at rest, +1 extending, -1 retracting")
    bumpers = [float(f[col]) for col in (nw.CF_BUMP_S_RET, nw.CF_BUMP_S_EXT)]
    if max(bumpers) > 0.0:
        add(f"{name}.F_bumper", "N", np.array([-bumper_force(
            float(xi), float(vi), float(f[nw.CF_STROKE]), *(float(f[col]) for col in (
                nw.CF_BUMP_S_RET, nw.CF_BUMP_K_RET, nw.CF_BUMP_C_RET, nw.CF_BUMP_S_EXT,
                nw.CF_BUMP_K_EXT, nw.CF_BUMP_C_EXT))) for xi, vi in zip(x, v, strict=True)]),
            "force of the elastic bumpers, against extension")
    if max(bumpers) > 0.0 or np.any(net.spear_i[:, nw.SI_PISTON] == c):
        add(f"{name}.E_kinetic", "J", 0.5 * float(f[nw.CF_MASS]) * v * v,
            "kinetic energy of the moving mass")
    aux = int(net.cyl_i[c, nw.CI_AUX])
    add(f"{name}.W_friction", "J", raw.y[:, aux], "work dissipated by friction")
    add(f"{name}.W_load", "J", raw.y[:, aux + 1],
        "work against the load, the springs and the atmosphere on the rod")


def _cushion_signals(out: _Signals, net: Network, raw: RawSolution, c: int) -> dict[str, str]:
    """The entry position of every air cushion of piston ``c`` as a signal, and the roles
    of its cushions: ``cushion_extended`` (the opening of the bore its spear closes at
    that end), ``cushion_extended_p`` and ``cushion_extended_W`` (pressure and gas work
    of the chamber it traps), ``cushion_extended_entry``; the same for the retracted end."""
    roles: dict[str, str] = {}
    for e, name in enumerate(net.edge_names):
        spear = int(net.edge_i[e, nw.EI_SPEAR])
        if spear < 0 or int(net.spear_i[spear, nw.SI_PISTON]) != c:
            continue
        x_open = float(net.spear_f[spear, nw.SF_X_OPEN])
        end = "extended" if x_open < float(net.spear_f[spear, nw.SF_X_SHUT]) else "retracted"
        chamber = net.node_names[int(net.edge_i[e, nw.EI_A])]
        out.add(f"{name}.x_entry", "m", np.full(raw.t.size, x_open),
                "piston position at which the spear enters the cushion bore")
        roles.update({f"cushion_{end}": f"{name}.opening", f"cushion_{end}_p": f"{chamber}.p",
                      f"cushion_{end}_W": f"{chamber}.W_out",
                      f"cushion_{end}_entry": f"{name}.x_entry"})
    return roles


def _poppet_signals(out: _Signals, net: Network, raw: RawSolution, F: np.ndarray,
                    A: np.ndarray, c: int) -> None:
    name = net.poppet_names[c]
    sx = int(net.poppet_i[c, nw.QI_STATE])
    out.add(f"{name}.lift", "m", raw.y[:, sx], "lift of the closing element (0 = on its seat)")
    out.add(f"{name}.lift_velocity", "m/s", raw.y[:, sx + 1], "velocity of the closing element")
    out.add(f"{name}.acceleration", "m/s^2", A[:, c], "acceleration of the closing element")
    out.add(f"{name}.F_open", "N", F[:, c],
            "opening force: set spring minus outlet pressure on the diaphragm and spring rate")
    aux = int(net.poppet_i[c, nw.QI_AUX])
    out.add(f"{name}.W_damping", "J", raw.y[:, aux], "work dissipated by the poppet's damping")


def _spool_signals(out: _Signals, net: Network, raw: RawSolution, OPEN: np.ndarray,
                   c: int) -> None:
    sx = int(net.spool_i[c, nw.OI_STATE])
    o = OPEN[:, int(net.spool_i[c, nw.OI_COMMAND])]
    regulators = [q for q in range(net.poppet_i.shape[0])
                  if int(net.poppet_i[q, nw.QI_SETPOINT]) == c]
    if regulators:
        q = regulators[0]
        name = net.state_names[sx].removesuffix(".setpoint")
        p0 = float(net.poppet_f[q, nw.QF_P0])
        span = float(net.poppet_f[q, nw.QF_F_SET] / net.poppet_f[q, nw.QF_A_DIAPHRAGM])
        reached = np.clip(0.5 * (raw.y[:, sx] + 1.0), 0.0, 1.0)
        out.add(f"{name}.p_set", "Pa", p0 + span * reached, "set pressure, as the set point "
                "has followed the command (absolute)")
        out.add(f"{name}.p_set_command", "Pa", p0 + span * o, "set pressure commanded "
                "(absolute)")
        out.add(f"{name}.voltage", "V", 10.0 * o, "the command as a 0-10 V signal")
        return
    name = net.state_names[sx].removesuffix(".spool")
    out.add(f"{name}.spool", "-", raw.y[:, sx], "spool position, -1 (fully P-B, A-RA) to 1 "
            "(fully P-A, B-RB), 0 centred")
    out.add(f"{name}.spool_velocity", "1/s", raw.y[:, sx + 1], "spool velocity")
    out.add(f"{name}.command", "-", np.clip(2.0 * o - 1.0, -1.0, 1.0),
            "spool command, -1 to 1")
    out.add(f"{name}.voltage", "V", 10.0 * o, "the command as a 0-10 V signal (5 V centre)")


def _edge_signals(out: _Signals, net: Network, P: np.ndarray, T: np.ndarray, Q: np.ndarray,
                  OPEN: np.ndarray) -> None:
    R, k = float(net.gas[nw.G_R]), float(net.gas[nw.G_K])
    critical = (2.0 / (k + 1.0)) ** (k / (k - 1.0))
    for e, name in enumerate(net.edge_names):
        a, b = int(net.edge_i[e, nw.EI_A]), int(net.edge_i[e, nw.EI_B])
        q = Q[:, e]
        forward = P[:, a] >= P[:, b]
        p_up = np.where(forward, P[:, a], P[:, b])
        p_dn = np.where(forward, P[:, b], P[:, a])
        T_up = np.where(forward, T[:, a], T[:, b])
        rho_up = p_up / (R * T_up)
        out.add(f"{name}.qm", "kg/s", q, "mass flow from its first to its second port")
        out.add(f"{name}.opening", "-", OPEN[:, e], "opening, 0 closed to 1 open")
        out.add(f"{name}.qv", "m^3/s", q / rho_up, "volume flow at upstream conditions")
        out.add(f"{name}.qn", "m^3/s ANR", q / RHO_ANR,
                "volume flow at normal conditions (ISO 8778)")
        if int(net.edge_i[e, nw.EI_LAW]) == LAW_LINEAR:
            continue
        area = _throat_area(net, e, OPEN[:, e])
        # jet speed in the throat: density after an isentropic expansion to the
        # downstream pressure, or to the critical pressure once choked
        ratio = np.maximum(p_dn / p_up, critical)
        rho_throat = rho_up * ratio ** (1.0 / k)
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.where(area > 0.0, np.abs(q) / (rho_throat * area), 0.0)
        out.add(f"{name}.u", "m/s", speed, "gas speed in the throat (effective area)")
