"""pneumo linearize: the linear model against the gas-spring closed form."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumo
from pneumo.circuit import network as nw
from pneumo.commissioning.linear_command import held_plant
from pneumo.plant.linear import linearize

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "examples" / "control" / "position_bang_bang.toml")


def closed_form(plant: Any) -> float:
    """sqrt((gamma pA A_A^2 / V_A + gamma pB A_B^2 / V_B) / M) at the plant's state [rad/s]."""
    net, out = plant.net, plant.read()
    gamma = float(net.gas[nw.G_K])
    A_A, A_B = net.cyl_f[0, nw.CF_ACAP], net.cyl_f[0, nw.CF_AANN]
    stroke, M = net.cyl_f[0, nw.CF_STROKE], net.cyl_f[0, nw.CF_MASS]
    names = list(net.node_names)
    x = out["cylinder.x"]
    V_A = net.node_f[names.index("cylinder.A"), nw.NF_V0] + A_A * x
    V_B = net.node_f[names.index("cylinder.B"), nw.NF_V0] + A_B * (stroke - x)
    return float(np.sqrt((gamma * out["cylinder.A.p"] * A_A**2 / V_A
                          + gamma * out["cylinder.B.p"] * A_B**2 / V_B) / M))


@pytest.mark.parametrize("overrides", [
    [],
    # another point: 20 kg at 300 mm, other pressures, no friction at all
    ["components.load.mass=20", "components.cylinder.x0=300 mm",
     "components.cylinder.pA0=3 bar abs", "components.cylinder.pB0=3.53 bar abs",
     "components.load.coulomb=0", "components.load.static=0", "components.load.viscous=0"],
])
def test_locked_chambers_give_the_gas_spring_frequency(overrides: list[str]) -> None:
    # a closed-centre valve in its centre shuts both chambers in
    plant = pneumo.load(SCENARIO, overrides).plant()
    plant.advance_to(0.2)
    model = linearize(plant)
    (omega,) = model.natural_frequencies()
    expected = closed_form(plant)
    assert omega == pytest.approx(expected, rel=0.01)
    assert omega == pytest.approx(expected, rel=1e-6)  # in fact to the difference step
    assert model.states[:2] == ["cylinder.x", "cylinder.v"]
    assert "cylinder.F_load" in model.inputs and "cylinder.A.p" in model.outputs


@pytest.mark.parametrize("x", [0.2, 0.37])
def test_a_held_position_gives_the_gas_spring_frequency_there(x: float) -> None:
    plant = held_plant(SCENARIO, [], x)
    out = plant.read()
    assert out["cylinder.x"] == x and out["cylinder.v"] == 0.0
    f = plant.net.cyl_f[0]
    # the chambers balance the load: pA A_cap = pB A_ann + p0 A_rod (+ F_load, 0 here)
    assert out["cylinder.A.p"] * f[nw.CF_ACAP] == pytest.approx(
        out["cylinder.B.p"] * f[nw.CF_AANN] + f[nw.CF_P0] * f[nw.CF_AROD], rel=1e-12)
    model = linearize(plant)
    (omega,) = model.natural_frequencies()
    assert omega == pytest.approx(closed_form(plant), rel=0.01)
    # not the frequency at the scenario's own 50 mm (104.2 rad/s): the position matters
    assert abs(omega / 104.2359 - 1.0) > 0.1
    # held: with every path shut the chambers' masses have no input but the openings
    assert model.u0[[k for k, n in enumerate(model.inputs) if n.endswith(".opening")]].max() == 0


def test_python_control_state_space_and_frequency_response() -> None:
    pytest.importorskip("control")
    plant = pneumo.load(SCENARIO).plant()
    model = linearize(plant)
    sys = model.to_control()
    assert sys.nstates == len(model.states)
    assert "cylinder_F_load" in sys.input_labels and "cylinder_x" in sys.output_labels
    # static compliance of the gas springs: x / F_load = -1 / k
    k = closed_form(plant) ** 2 * float(plant.net.cyl_f[0, nw.CF_MASS])
    g = model.frequency_response("cylinder.x", "cylinder.F_load", np.array([1e-3]))[0]
    assert g.real == pytest.approx(-1.0 / k, rel=1e-3)


def test_cli_prints_the_matrices_and_plots(pneumo_cli: Any, tmp_path: Path) -> None:
    done = pneumo_cli(["linearize", SCENARIO, "--at", "t=0.2 s", "--plot", "bode.png"],
                      tmp_path)
    assert done.returncode == 0, done.stderr
    # the scenario's controller runs up to the instant (the schedule alone gave 104.2 rad/s)
    assert "A (6 x 6)" in done.stdout and "at t = 0.2 s (closed loop)" in done.stdout
    assert "natural frequencies: 87.4" in done.stdout
    assert (tmp_path / "bode.png").stat().st_size > 10_000
    held = pneumo_cli(["linearize", SCENARIO, "--at", "x=200 mm"], tmp_path)
    assert held.returncode == 0, held.stderr
    assert "at x = 0.2 m held, chambers shut in" in held.stdout
    for at, message in (("y=3", "'t=TIME' or 'x=POSITION'"), ("x=3 s", "'x=POSITION'"),
                        ("x=0.5 m", "inside cylinder's stroke, 0 to 0.4 m")):
        bad = pneumo_cli(["linearize", SCENARIO, "--at", at], tmp_path)
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
