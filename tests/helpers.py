"""Shared helpers of the tests (their fixtures are in conftest.py).

Scenario files written into a temporary folder and loaded with ``pneumo.load``,
the names of a network's volumes and reservoirs, the bookkeeping balances of a
result, and a crossing-point interpolation.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

import pneumo
from pneumo.circuit.network import CF_MASS, CHAMBER, RESERVOIR, Network
from pneumo.results.result import Result
from pneumo.simulation import Simulation

#: the checkout's sources (the tests import the installed package, :data:`PACKAGE`)
SRC = Path(__file__).resolve().parents[1] / "src"
#: the folder of the pneumo the tests and their subprocesses import: the installed one
PACKAGE = Path(pneumo.__file__).resolve().parent

#: the ``pneumo_cli`` fixture: ``python -m pneumo ARGS`` in a folder (see conftest.py)
PneumoCli = Callable[[list[str], Path], "subprocess.CompletedProcess[str]"]
#: the ``run_cli`` fixture: ``pneumo ARGS`` in this process, in a folder (see conftest.py)
RunCli = Callable[..., Any]

#: the reference scenarios of shared/benchmarks/README.md, built in
REFERENCE_SCENARIOS = ("S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8", "S9")

R_AIR = 287.05
K_AIR = 1.4
CP_AIR = K_AIR * R_AIR / (K_AIR - 1.0)
RHO0 = 1.185
T0 = 293.15
P_AMB = 1.0e5


def write_scenario(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    """Write a scenario TOML string to ``tmp_path / name`` and return the path."""
    path = Path(tmp_path) / name
    path.write_text(text)
    return path


def load_text(tmp_path: Path, text: str, overrides: Iterable[str] = (),
              name: str = "scenario.toml") -> Simulation:
    """Write a scenario TOML string into ``tmp_path`` and load it with :func:`pneumo.load`."""
    return pneumo.load(write_scenario(tmp_path, text, name), overrides=list(overrides))


def volume_names(net: Network) -> list[str]:
    """Names of the gas volumes (tanks and chambers) of a network."""
    return [n for i, n in enumerate(net.node_names) if net.node_i[i, 0] != RESERVOIR]


def chamber_names(net: Network) -> list[str]:
    """Names of the cylinder chambers of a network."""
    return [n for i, n in enumerate(net.node_names) if net.node_i[i, 0] == CHAMBER]


def reservoir_names(net: Network) -> list[str]:
    """Names of the reservoirs (sources and ambients) of a network."""
    return [n for i, n in enumerate(net.node_names) if net.node_i[i, 0] == RESERVOIR]


def mass_balance(result: Result, net: Network) -> tuple[np.ndarray, float]:
    """Gas mass in the volumes minus the mass delivered by the reservoirs, and its scale [kg].

    The first array is constant over the run when mass is conserved; the scale is
    the largest magnitude of any term, for a relative tolerance.
    """
    terms = [result[f"{v}.m"] for v in volume_names(net)]
    terms += [-result[f"{r}.m_delivered"] for r in reservoir_names(net)]
    total = np.sum(terms, axis=0)
    scale = float(np.max(np.sum(np.abs(terms), axis=0)))
    return total, scale


def energy_balance(result: Result, net: Network) -> tuple[np.ndarray, float]:
    """``sum U + sum W_out - sum Q_in - sum H_delivered`` over the run, and its scale [J]."""
    terms = []
    for v in volume_names(net):
        terms += [result[f"{v}.U"], result[f"{v}.W_out"], -result[f"{v}.Q_in"]]
    terms += [-result[f"{r}.H_delivered"] for r in reservoir_names(net)]
    total = np.sum(terms, axis=0)
    scale = float(np.max(np.sum(np.abs(terms), axis=0)))
    return total, scale


def mechanical_balance(result: Result, net: Network) -> tuple[np.ndarray, np.ndarray, float]:
    """Residual of 1/2 M v^2 = sum W_out - W_friction - W_load - energy lost at events [J],
    the rows not at an event time (recorded before and after its map), and the largest
    gas work [J], for a circuit with one cylinder."""
    M = float(net.cyl_f[0, CF_MASS])
    kinetic = 0.5 * M * result["cylinder.v"] ** 2
    work = sum(result[f"{c}.W_out"] for c in chamber_names(net))
    lost = np.zeros_like(result.t)
    for ev in result.events:
        lost += np.where(result.t > ev.t, ev.energy_lost, 0.0)
    residual = kinetic - (work - result["cylinder.W_friction"] - result["cylinder.W_load"]
                          - lost)
    keep = ~np.isin(result.t, [ev.t for ev in result.events])
    return residual, keep, float(np.max(np.abs(work)))


def relative_drift(total: np.ndarray, scale: float) -> float:
    """Largest departure of ``total`` from its initial value, relative to ``scale``."""
    return float(np.max(np.abs(total - total[0])) / scale)


def crossing(x: np.ndarray, y: np.ndarray, level: float) -> float:
    """``y`` where ``x`` first crosses ``level``, linearly interpolated between records.

    >>> crossing(np.array([0.0, 1.0, 2.0]), np.array([10.0, 20.0, 30.0]), 1.5)
    25.0
    """
    above = (x - level) >= 0.0
    idx = np.nonzero(above != above[0])[0]
    if idx.size == 0:
        raise ValueError(f"the signal never crosses {level}")
    i = int(idx[0])
    x0, x1, y0, y1 = x[i - 1], x[i], y[i - 1], y[i]
    return float(y0 + (y1 - y0) * (level - x0) / (x1 - x0))


def tank_circuit(*, tank_p: str, tank_T: str, thermal: str, charge: bool,
                 C: str = "1.0 dm^3/(s bar)", b: float = 0.3, V: str = "1.0 L",
                 source_p: str = "7 bar abs", source_T: str = "293.15 K",
                 t_end: str = "1.0 s", max_step: str = "2 ms") -> str:
    """A scenario without a cylinder: a tank charged from a source or discharged to ambient.

    The tank's gas flows through the P-A path of a 5/2 valve held in ``extend``:
    with ``charge`` P is joined to a source and A to the tank, otherwise P to the
    tank and A to the ambient.  B, RA and RB open onto ambients of their own.
    """
    if charge:
        supply = f"""
[components.src]
type = "source"
p = "{source_p}"
T = "{source_T}"
"""
        first = '["src", "valve.P"], ["valve.A", "tank"]'
    else:
        supply = """
[components.out]
type = "ambient"
"""
        first = '["tank", "valve.P"], ["valve.A", "out"]'
    return f"""
[scenario]
name = "tank"
description = "tank {'charged' if charge else 'discharged'} through one valve path"

[simulation]
t_end = "{t_end}"
max_step = "{max_step}"

[gas]
R = "287.05 J/(kg K)"
gamma = 1.4
thermal = "{thermal}"

[ambient]
p = "1.0e5 Pa abs"
T = "293.15 K"

[flow_reference]
rho0 = "1.185 kg/m^3"
T0 = "293.15 K"
b_laminar = 0.999

[components.tank]
type = "tank"
V = "{V}"
p = "{tank_p}"
T = "{tank_T}"
{supply}
[components.amb_b]
type = "ambient"

[components.amb_ra]
type = "ambient"

[components.amb_rb]
type = "ambient"

[components.valve]
type = "valve_5_2"
switching_time = "0 s"
flow = {{ law = "iso6358", C = "{C}", b = {b}, m = 0.5 }}

[circuit]
connections = [
    {first},
    ["valve.B", "amb_b"],
    ["valve.RA", "amb_ra"],
    ["valve.RB", "amb_rb"],
]

[schedule.valve]
initial = "extend"
"""


def vented_cylinder(*, x0: str = "200 mm", mass: str = "5 kg", rod: str = "36 mm",
                    t_end: str = "0.5 s") -> str:
    """An 80 mm cylinder at rest mid-stroke; chambers and source at ambient; no friction."""
    return f"""
[scenario]
name = "vented"
description = "cylinder vented on both sides, frictionless"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "adiabatic"

[ambient]
p = "1.0e5 Pa abs"
T = "293.15 K"

[components.supply]
type = "source"
p = "1.0e5 Pa abs"
T = "293.15 K"

[components.exhaust]
type = "ambient"

[components.valve]
type = "valve_5_2"
flow = {{ law = "iso6358", C = "4.0 dm^3/(s bar)", b = 0.3, m = 0.5 }}

[components.cylinder]
type = "cylinder"
bore = "80 mm"
rod = "{rod}"
stroke = "400 mm"
dead_volume_A = "5.0e-5 m^3"
dead_volume_B = "5.0e-5 m^3"
x0 = "{x0}"
pA0 = "1.0e5 Pa abs"
pB0 = "1.0e5 Pa abs"
TA0 = "293.15 K"
TB0 = "293.15 K"

[components.load]
type = "load"
mass = "{mass}"
force = "0 N"
coulomb = "0 N"
static = "0 N"
viscous = "0 N s/m"

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "cylinder.A"],
    ["valve.B", "cylinder.B"],
    ["valve.RA", "valve.RB", "exhaust"],
    ["cylinder.rod", "load.rod"],
]

[schedule.valve]
initial = "extend"
"""
