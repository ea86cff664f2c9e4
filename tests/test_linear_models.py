"""Linear models a control engineer can use: physical states, minimal SISO transfer
functions with a finite gain where the physics has one, JSON, the closed loop's point."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.circuit import network as nw
from pneumo.cli import main
from pneumo.commissioning.linear_command import held_plant
from pneumo.plant.linear import linearize
from pneumo.plant.minimal import dc_gain, minimal_realisation, transfer_function

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "examples" / "control" / "position_bang_bang.toml")
#: the scenario's moving mass [kg] and viscous friction [N s/m]
MASS, VISCOUS = 5.0, 100.0


def gas_spring_stiffness(plant: pneumo.plant.stepping.Plant) -> float:
    """k = gamma pA A_A^2 / V_A + gamma pB A_B^2 / V_B of two shut-in adiabatic chambers
    [N/m], from the plant's outputs and its geometry alone."""
    net, out = plant.net, plant.read()
    gamma = float(net.gas[nw.G_K])
    A_A, A_B = net.cyl_f[0, nw.CF_ACAP], net.cyl_f[0, nw.CF_AANN]
    stroke = net.cyl_f[0, nw.CF_STROKE]
    names = list(net.node_names)
    x = out["cylinder.x"]
    V_A = net.node_f[names.index("cylinder.A"), nw.NF_V0] + A_A * x
    V_B = net.node_f[names.index("cylinder.B"), nw.NF_V0] + A_B * (stroke - x)
    return float(gamma * out["cylinder.A.p"] * A_A**2 / V_A
                 + gamma * out["cylinder.B.p"] * A_B**2 / V_B)


@pytest.fixture(scope="module")
def held() -> tuple[pneumo.plant.stepping.Plant, object]:
    plant = held_plant(SCENARIO, [], 0.2)
    return plant, linearize(plant)


def test_states_are_positions_pressures_and_temperatures(held: tuple) -> None:
    plant, model = held
    assert model.states == ["cylinder.x", "cylinder.v", "cylinder.A.p", "cylinder.A.T",
                            "cylinder.B.p", "cylinder.B.T"]
    out = plant.read()
    for k, name in enumerate(model.states):
        assert model.x0[k] == pytest.approx(out[name], rel=1e-12)
    # the outputs that are states are read exactly
    assert model.C[model.outputs.index("cylinder.A.p")].tolist() == [0, 0, 1, 0, 0, 0]
    # an adiabatic shut-in chamber: dp/dt = -gamma p A_A v / V_A, the A row's v column
    gamma = float(plant.net.gas[nw.G_K])
    A_A = plant.net.cyl_f[0, nw.CF_ACAP]
    V_A = plant.net.node_f[list(plant.net.node_names).index("cylinder.A"), nw.NF_V0] + A_A * 0.2
    assert model.A[2, 1] == pytest.approx(-gamma * out["cylinder.A.p"] * A_A / V_A, rel=1e-6)


def test_load_force_to_position_is_the_gas_spring_with_a_finite_gain(held: tuple) -> None:
    plant, model = held
    siso = model.siso("cylinder.x", "cylinder.F_load")
    # M x'' = -F - f_v x' - k x: x / F = -(1/M) / (s^2 + (f_v/M) s + k/M)
    k = gas_spring_stiffness(plant)
    assert siso.order == 2
    assert siso.num.tolist() == pytest.approx([-1.0 / MASS], rel=1e-6)
    assert siso.den.tolist() == pytest.approx([1.0, VISCOUS / MASS, k / MASS], rel=1e-5)
    assert siso.dcgain == pytest.approx(-1.0 / k, rel=1e-5)
    assert np.isfinite(siso.dcgain)
    # python-control's own dcgain of the clean transfer function agrees
    pytest.importorskip("control")
    assert float(np.real(siso.to_control().dcgain())) == pytest.approx(-1.0 / k, rel=1e-5)


def test_an_opening_to_position_is_an_integrator_with_no_junk_terms(held: tuple) -> None:
    _, model = held
    siso = model.siso("cylinder.x", "valve.P_A.opening")
    assert siso.den[-1] == 0.0 and np.isinf(siso.dcgain)
    assert siso.order == 3 and siso.num.size == 1
    assert 0.0 in siso.poles.tolist()


def test_minimal_realisation_recovers_a_hidden_system() -> None:
    rng = np.random.default_rng(7)
    # a 2nd-order system, plus an uncontrollable and an unobservable mode, mixed up
    A = np.diag([-1.0, -4.0, 0.0, -2.0])
    A[0, 1] = 3.0
    B = np.array([[0.0], [1.0], [0.0], [1.0]])
    C = np.array([[1.0, 0.0, 1.0, 0.0]])
    T, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    Am, Bm, Cm = T @ A @ T.T, T @ B, C @ T.T
    Ar, Br, Cr, Dr = minimal_realisation(Am, Bm, Cm, np.zeros((1, 1)))
    assert Ar.shape == (2, 2)
    num, den = transfer_function(Ar, Br, Cr, Dr)
    # x1 / u = 3 / ((s + 1)(s + 4))
    assert num.tolist() == pytest.approx([3.0], rel=1e-9)
    assert den.tolist() == pytest.approx([1.0, 5.0, 4.0], rel=1e-9)
    assert dc_gain(num, den) == pytest.approx(0.75, rel=1e-9)


def test_the_time_point_runs_the_controller(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    at = 0.15
    result = pneumo.load(SCENARIO, [f"simulation.t_end={at} s"]).run()
    path = tmp_path / "model.json"
    assert main(["linearize", SCENARIO, "--at", f"t={at} s", "--json", str(path),
                 "--input", "cylinder.F_load", "--output", "cylinder.x"]) == 0
    printed = capsys.readouterr().out
    assert "(closed loop)" in printed and "transfer function cylinder.F_load" in printed
    doc = json.loads(path.read_text())
    x0 = dict(zip(doc["states"], doc["x0"], strict=True))
    # the operating point is where the closed loop is at that instant...
    assert x0["cylinder.x"] == pytest.approx(float(result["cylinder.x"][-1]), rel=1e-9)
    assert x0["cylinder.A.p"] == pytest.approx(float(result["cylinder.A.p"][-1]), rel=1e-9)
    # ... not where the scenario's schedule alone takes the plant
    schedule = pneumo.load(SCENARIO).plant()
    schedule.advance_to(at)
    assert abs(schedule.read()["cylinder.x"] - x0["cylinder.x"]) > 1e-3
    assert {"states", "inputs", "outputs", "A", "B", "C", "D", "poles"} <= set(doc)
    n = len(doc["states"])
    assert np.array(doc["A"]).shape == (n, n) and len(doc["poles"]) == n


def test_json_to_standard_output_is_valid_and_never_infinite(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linearize", SCENARIO, "--at", "x=0.2 m", "--json", "-",
                 "--input", "valve.P_A.opening"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["transfer_function"]["dcgain"] is None  # an integrator: no steady state
    assert "Infinity" not in captured.out and "linear model of" in captured.err
