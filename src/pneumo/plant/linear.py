"""Linear models of the plant: A, B, C, D at an operating point, by central differences.

The state derivative is the kernel's own :func:`pneumo.solvers.kernel.evaluate` with
the inputs held at their values at the operating point; :func:`linearize`
differentiates it and the plant's outputs with respect to every dynamic state and
every continuous input (path openings, load forces).  The states are the ones an
engineer reads: every piston's position and velocity, every gas volume's pressure
and temperature (an isothermal volume's pressure alone), poppet lifts, spool
positions and line flows.  The kernel integrates mass and internal energy; the
change of coordinates is

.. math::

    p = (\\gamma - 1) \\frac{U}{V(x)}, \\qquad T = \\frac{U}{m c_v}, \\qquad
    \\dot p = (\\gamma - 1) \\frac{\\dot U V - U \\dot V}{V^2}, \\qquad
    \\dot T = \\frac{\\dot U m - U \\dot m}{m^2 c_v}

(an isothermal volume: :math:`p = m R T_w / V`), with :math:`\\dot V = \\pm A\\, v` for a
cylinder chamber.  The bookkeeping integrals (friction and load work, delivered mass
and enthalpy, heat and work of a chamber) are not states of the linear model.

A piston at rest in mid-stroke is stuck by static friction, which has no linear
model; it is linearized as sliding (the friction's constant part does not enter A).

With both chambers shut in (a closed-centre valve in its centre) the piston rides on
two gas springs.  For adiabatic chambers the natural frequency is

.. math::

    \\omega_n = \\sqrt{\\frac{1}{M}\\left(\\frac{\\gamma p_A A_A^2}{V_A}
                + \\frac{\\gamma p_B A_B^2}{V_B}\\right)}

(e.g. H. Murrenhoff, *Grundlagen der Fluidtechnik, Teil 2: Pneumatik*, the
pneumatic spring), which the tests check the linear model against.  One input to one
output (:meth:`LinearModel.siso`) is reduced to its minimal realisation
(:mod:`pneumo.plant.minimal`): a shut-in chamber's mass is a pole at zero that no
input reaches, and it goes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.layout import GAS, Inputs
from pneumo.plant.minimal import dc_gain, minimal_realisation, transfer_function
from pneumo.solvers import kernel

#: state names ending so are integrals kept for the record, not dynamic states
BOOKKEEPING = (".W_friction", ".W_load", ".m_delivered", ".H_delivered", ".Q_in", ".W_out")
#: relative size of the central-difference steps
REL_STEP = 1e-6


@dataclass
class OperatingPoint:
    """Where a plant is linearized: time [s], the kernel's state vector and modes, every
    path's opening [-] and every piston's load force [N]."""

    t: float
    y: np.ndarray
    mode: np.ndarray
    openings: np.ndarray
    force: np.ndarray


@dataclass
class Siso:
    """One input to one output, minimal: ``num(s) / den(s)`` (highest power first, the
    denominator monic), its poles and zeros [1/s] and its steady-state gain."""

    input: str
    output: str
    num: np.ndarray
    den: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray
    dcgain: float
    order: int

    def to_control(self) -> Any:
        """The transfer function as a python-control ``TransferFunction``."""
        import control

        return control.tf(self.num, self.den, inputs=[control_name(self.input)],
                          outputs=[control_name(self.output)])


@dataclass
class LinearModel:
    """``dx/dt = A dx + B du``, ``dy = C dx + D du`` about an operating point (SI units).

    ``states``, ``inputs`` and ``outputs`` name the rows and columns; ``x0``, ``u0`` and
    ``y0`` are the operating point, at the plant time ``t`` [s]; ``scale`` the typical
    size of every state, in its unit.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    t: float
    scale: np.ndarray | None = None

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s]."""
        return np.linalg.eigvals(self.A)

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies of the oscillating modes, ascending [rad/s]."""
        poles = self.poles()
        return np.sort(np.abs(poles[poles.imag > 0]))

    def to_control(self) -> Any:
        """The model as a python-control ``StateSpace`` with named signals.

        python-control does not allow ``.`` in a signal name: there ``cylinder.x``
        reads ``cylinder_x`` (:func:`control_name`).
        """
        import control

        return control.ss(self.A, self.B, self.C, self.D,
                          states=[control_name(n) for n in self.states],
                          inputs=[control_name(n) for n in self.inputs],
                          outputs=[control_name(n) for n in self.outputs])

    def frequency_response(self, output: str, input: str, omega: np.ndarray) -> np.ndarray:
        """The complex response from ``input`` to ``output`` at ``omega`` [rad/s]."""
        i, o = self.inputs.index(input), self.outputs.index(output)
        eye = np.eye(self.A.shape[0])
        return np.array([self.C[o] @ np.linalg.solve(1j * w * eye - self.A, self.B[:, i])
                         + self.D[o, i] for w in omega])

    def minimal(self, output: str, input: str
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` of ``input`` to ``output``, without the modes one cannot move
        or the other cannot see."""
        i, o = self.inputs.index(input), self.outputs.index(output)
        return minimal_realisation(self.A, self.B[:, [i]], self.C[[o], :],
                                   self.D[[o]][:, [i]], self.scale)

    def siso(self, output: str, input: str) -> Siso:
        """The minimal transfer function from ``input`` to ``output``."""
        A, B, C, D = self.minimal(output, input)
        num, den = transfer_function(A, B, C, D)
        zeros = np.roots(num) if num.size > 1 else np.zeros(0, dtype=complex)
        # the cleaned denominator's roots: a pole at zero is exactly zero
        poles = np.roots(den) if den.size > 1 else np.zeros(0, dtype=complex)
        return Siso(input, output, num, den, poles, zeros,
                    dc_gain(num, den), A.shape[0])

    def zeros(self, output: str, input: str) -> np.ndarray:
        """Transmission zeros from ``input`` to ``output`` [1/s]."""
        return self.siso(output, input).zeros


def control_name(name: str) -> str:
    """A signal name as python-control takes it.

    >>> control_name("valve.P_A.opening")
    'valve_P_A_opening'
    """
    return name.replace(".", "_")


def plant_point(plant: Any) -> OperatingPoint:
    """The operating point of a :class:`pneumo.plant.stepping.Plant` at its time."""
    st = plant._state
    t = float(plant.t)
    y = (st.ahead[1].y[-1] if st.ahead is not None else st.y).astype(float).copy()
    mode = (st.ahead[1].mode[-1] if st.ahead is not None else st.mode).astype(np.int64).copy()
    u_now = plant._inputs(t, t)
    seg = kernel.segment_of(t, u_now.seg_t, 0)
    openings = np.array([kernel.segment_opening(seg, e, t, u_now)
                         for e in range(u_now.seg_open.shape[1])])
    return OperatingPoint(t, y, mode, openings, u_now.force.copy())


def result_point(plant: Any, result: Any) -> OperatingPoint:
    """The operating point at the end of a run's ``result`` (a closed loop's, say): its
    last recorded state, modes, openings and load forces; the openings the run does not
    record are ``plant``'s (the same scenario's plant, not driven)."""
    net = plant.net
    base = plant_point(plant)
    y = np.array([float(result[name][-1]) for name in net.state_names])
    mode = np.array([round(float(result[f"{c}.mode"][-1])) for c in net.cyl_names],
                    dtype=np.int64)
    openings = base.openings.copy()
    for e, name in enumerate(net.edge_names):
        if f"{name}.opening" in result.signals:
            openings[e] = float(result[f"{name}.opening"][-1])
    force = base.force.copy()
    for c, name in enumerate(net.cyl_names):
        if f"{name}.F_load" in result.signals:
            force[c] = float(result[f"{name}.F_load"][-1])
    return OperatingPoint(float(result.t[-1]), y, mode, openings, force)


class _Coordinates:
    """The change from the kernel's states (m, U of every volume) to the physical ones
    (p, T), and back; the other states are kept as they are."""

    def __init__(self, net: nw.Network):
        self.net = net
        gas = net.gas
        self.R = float(gas[GAS.f.R])
        self.k = float(gas[GAS.f.k])
        self.cv = self.R / (self.k - 1.0)
        #: (state index of m, node row, piston state index or -1, isothermal)
        self.volumes: list[tuple[int, int, int, bool]] = []
        names = list(net.state_names)
        for i, node in enumerate(net.node_names):
            if int(net.node_i[i, nw.NI_KIND]) == nw.RESERVOIR:
                continue
            s = int(net.node_i[i, nw.NI_STATE])
            sx = -1
            if int(net.node_i[i, nw.NI_KIND]) == nw.CHAMBER:
                sx = int(net.cyl_i[int(net.node_i[i, nw.NI_CYL]), nw.CI_STATE])
            iso = int(net.node_i[i, nw.NI_THERMAL]) == nw.ISOTHERMAL
            self.volumes.append((s, i, sx, iso))
            names[s] = f"{node}.p"
            # an isothermal volume's U follows from nothing the model uses: kept aside
            names[s + 1] = f"{node}.U" if iso else f"{node}.T"
        self.names = names
        self.isothermal_energy = {s + 1 for s, _, _, iso in self.volumes if iso}

    def _volume(self, i: int, sx: int, y: np.ndarray) -> tuple[float, float]:
        """Volume [m^3] of node ``i`` and its rate per unit piston velocity [m^2]."""
        f = self.net.node_f[i]
        if sx < 0:
            return float(f[nw.NF_V0]), 0.0
        c = int(self.net.node_i[i, nw.NI_CYL])
        x = y[sx]
        side = float(f[nw.NF_SIDE])
        stroke = float(self.net.cyl_f[c, nw.CF_STROKE])
        V = f[nw.NF_V0] + f[nw.NF_AREA] * (x if side > 0.0 else stroke - x)
        return float(V), side * float(f[nw.NF_AREA])

    def physical(self, y: np.ndarray) -> np.ndarray:
        """The physical state of the kernel's state ``y``."""
        z = y.copy()
        for s, i, sx, iso in self.volumes:
            V, _ = self._volume(i, sx, y)
            m, U = y[s], y[s + 1]
            if iso:
                z[s] = m * self.R * self.net.node_f[i, nw.NF_TWALL] / V
            else:
                z[s] = (self.k - 1.0) * U / V
                z[s + 1] = U / (m * self.cv)
        return z

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """``G = dz/dy`` at the kernel's state ``y``: a deviation of the kernel's states
        ``dy`` is the deviation ``G dy`` of the physical ones."""
        G = np.eye(y.size)
        for s, i, sx, iso in self.volumes:
            V, dVdx = self._volume(i, sx, y)
            m, U = y[s], y[s + 1]
            if iso:
                RT = self.R * self.net.node_f[i, nw.NF_TWALL]
                G[s, s] = RT / V
                G[s, s + 1] = 0.0
                if sx >= 0:
                    G[s, sx] = -m * RT * dVdx / V**2
            else:
                G[s, s] = 0.0
                G[s, s + 1] = (self.k - 1.0) / V
                if sx >= 0:
                    G[s, sx] = -(self.k - 1.0) * U * dVdx / V**2
                G[s + 1, s] = -U / (m * m * self.cv)
                G[s + 1, s + 1] = 1.0 / (m * self.cv)
        return G

    def scale(self, j: int, z0: np.ndarray) -> float:
        """Typical size of physical state ``j`` [its unit]."""
        name = self.names[j]
        if name.endswith((".p", ".T")):
            return max(abs(float(z0[j])), 1.0)
        return max(abs(float(z0[j])), float(self.net.scale[j]))


def linearize(plant: Any, point: OperatingPoint | None = None) -> LinearModel:
    """The linear model of ``plant`` (a :class:`pneumo.plant.stepping.Plant`) at its time,
    or at ``point`` (:func:`result_point`: the end of a closed-loop run).

    Advance the plant to the operating point first (``plant.advance_to(0.2)``, or hold
    it where you want it); its inputs then are the operating point's.  The model is
    taken in the kernel's states by central differences, then written in the physical
    deviations ``dz = G dy`` (``G`` the exact Jacobian of the change of coordinates):
    ``A_z = G A G^-1``, ``B_z = G B``, ``C_z = C G^-1``, the same poles and transfer
    functions whether or not the plant is at rest there.
    """
    point = point if point is not None else plant_point(plant)
    net = plant.net
    P = net.plant_arrays()
    w = kernel.new_work(P)
    mode = point.mode.copy()
    # a stuck piston is linearized as sliding
    mode[mode == 0] = 1
    in_names = [n for n in plant.inputs if n.endswith((".opening", ".F_load"))]
    where: list[tuple[str, int]] = []
    for name in in_names:
        base, _, rest = name.partition(".")
        if rest == "F_load":
            where.append(("force", plant._pistons[base]))
        else:
            where.append(("open", plant._edge[f"{base}.{rest.removesuffix('.opening')}"]))
    t = point.t

    def f(yy: np.ndarray, uu: np.ndarray) -> np.ndarray:
        opening = point.openings.copy()
        force = point.force.copy()
        for k, (kind, index) in enumerate(where):
            if kind == "force":
                force[index] = uu[k]
            else:
                opening[index] = uu[k]
        seg_open = np.repeat(opening[None, :, None], 2, axis=2)
        u = Inputs(np.array([t, t + 1e6]), seg_open, force)
        dy = np.empty(yy.size)
        kernel.evaluate(0, t, yy, mode, P, u, dy, w)
        return dy

    out_names = list(plant.outputs)

    def outputs(yy: np.ndarray) -> np.ndarray:
        out = plant._outputs(yy)
        return np.array([out[n] for n in out_names])

    y = point.y.astype(float)
    u0 = np.array([point.force[i] if kind == "force" else point.openings[i]
                   for kind, i in where])
    coords = _Coordinates(net)
    keep = [j for j, n in enumerate(net.state_names)
            if not n.endswith(BOOKKEEPING) and j not in coords.isothermal_energy]
    kernel_scale = np.asarray(net.scale, dtype=float)
    n, m, q = len(keep), len(in_names), len(out_names)
    A, C = np.zeros((n, n)), np.zeros((q, n))
    B, D = np.zeros((n, m)), np.zeros((q, m))
    for col, j in enumerate(keep):
        h = REL_STEP * max(abs(y[j]), kernel_scale[j])
        up, down = y.copy(), y.copy()
        up[j] += h
        down[j] -= h
        A[:, col] = ((f(up, u0) - f(down, u0)) / (2 * h))[keep]
        C[:, col] = (outputs(up) - outputs(down)) / (2 * h)
    for k in range(m):
        h = REL_STEP * max(abs(u0[k]), 1.0)
        up, down = u0.copy(), u0.copy()
        up[k] += h
        down[k] -= h
        B[:, k] = ((f(y, up) - f(y, down)) / (2 * h))[keep]
    G = coords.jacobian(y)[np.ix_(keep, keep)]
    A = G @ np.linalg.solve(G.T, A.T).T
    B = G @ B
    C = np.linalg.solve(G.T, C.T).T
    z0 = coords.physical(y)
    names = [coords.names[j] for j in keep]
    # an output that is a state is exactly that state: no round-off in C
    for o, name in enumerate(out_names):
        if name in names:
            C[o] = 0.0
            C[o, names.index(name)] = 1.0
    scale = np.array([coords.scale(j, z0) for j in keep])
    return LinearModel(A, B, C, D, names, in_names, out_names, z0[keep], u0, outputs(y), t,
                       scale)
