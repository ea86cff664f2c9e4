"""A controller of one's own: a step in a .py beside the scenario, named from it, checked
against the export subset at load, run, exported and proven like a built-in."""

from __future__ import annotations

import ast
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pneumo import cli
from pneumo.control.controllers import CONTROLLERS
from pneumo.control.interface import I, O, controller, slots, spec_of
from pneumo.errors import InputError
from pneumo.export.commands import compare
from pneumo.simulation import load

CUSTOM = Path(__file__).resolve().parents[1] / "examples" / "control" / "custom"
SCENARIO = CUSTOM / "pd_force.toml"

GOOD = '''
import numpy as np
from pneumo.control import I, O, controller, slots

P = slots("k", "band")
S = slots("last",)


@controller(P, S, setpoint="length", defaults={"k": 1.0, "band": "1 mm"},
            dimensions={"k": "ratio", "band": "length"})
def step(p, s, i, o):
    """Extend below the set-point, retract above it."""
    e = p[P.k] * (i[I.setpoint] - i[I.x])
    o[O.command_A] = 1.0 if e > p[P.band] else (-1.0 if e < -p[P.band] else 0.0)
    o[O.command_B] = 0.0
    o[O.duty] = 1.0
    s[S.last] = e
'''


def _scenario(tmp_path: Path, controller: str, source: str = GOOD, name: str = "mine.py",
              gains: str = "") -> Path:
    """A copy of the example's scenario in ``tmp_path`` naming ``controller``."""
    (tmp_path / name).write_text(textwrap.dedent(source))
    text = SCENARIO.read_text().replace('controller = "pd_force.py:pd_force_step"',
                                        f'controller = "{controller}"')
    if gains:
        text = text.replace("[control.sensors.position]", f"[control.gains]\n{gains}\n\n"
                            "[control.sensors.position]")
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def _error(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> str:
    """The one line ``pneumo run`` prints for ``path`` (exit code 2, no traceback)."""
    assert cli.main(["run", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_slots_are_named_indices() -> None:
    P = slots("kp", "kd", "tau")
    assert (P.kp, P.kd, P.tau) == (0, 1, 2) and P._fields == ("kp", "kd", "tau")
    assert (I.x, I.setpoint, I.limit_extended, O.command_A, O.duty) == (2, 6, 8, 0, 2)
    for bad in (("kp", "kp"), ("2x",), ("_hidden",), ()):
        with pytest.raises(ValueError):
            slots(*bad)


def test_the_builtins_are_declared_as_yours_are() -> None:
    for name, spec in CONTROLLERS.items():
        assert spec_of(spec.step) is spec and spec.source is None and spec.name == name


def test_the_example_runs_from_any_folder(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)  # the .py is found beside the scenario, not in the cwd
    sim = load(SCENARIO)
    spec = sim.control.spec  # type: ignore[union-attr]
    assert spec.name == "pd_force" and spec.source == str(CUSTOM / "pd_force.py")
    assert sim.scenario.control.controller == f"{CUSTOM / 'pd_force.py'}:pd_force_step"
    metrics = sim.run().metrics()
    assert abs(metrics["x_final"] - 0.3) < 0.5e-3  # it reaches its last set-point
    # the plant's parameters come from the cylinder, the others from the defaults (SI)
    params = dict(zip(spec.params, sim.control.params, strict=True))  # type: ignore[union-attr]
    assert params["kp"] == 20e3 and params["tol"] == 0.05e-3
    assert params["A_cap"] == pytest.approx(np.pi / 4 * 0.08**2)


def test_gains_of_your_own_controller_take_units(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = _scenario(tmp_path, "mine.py:step", gains='band = "2 mm"')
    sim = load(path)
    assert list(sim.control.params) == [1.0, 2e-3]  # type: ignore[union-attr]
    err = _error(path, capsys, "--set", 'control.gains.band="3 ms"')
    assert "control.gains.band" in err and "length" in err
    err = _error(path, capsys, "--set", "control.gains.kp=3")
    assert "control.gains.kp" in err and "k, band" in err


def test_sil_proves_your_own_controller(capsys: pytest.CaptureFixture[str]) -> None:
    if shutil.which("gcc") is None:
        pytest.skip("gcc not found: install the Debian package 'gcc'")
    result = compare(str(SCENARIO), ["simulation.t_end=0.5"])
    assert result.identical and result.samples == 500
    assert cli.main(["sil", str(SCENARIO), "--set", "simulation.t_end=0.2"]) == 0
    assert "identical" in capsys.readouterr().out


def test_export_names_the_files_after_your_controller(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert cli.main(["export-controller", str(SCENARIO), "--target", "st", "-o", str(out)]) == 0
    text = (out / "FB_pd_force.st").read_text()
    assert "par_kp : LREAL := 20000.0; (* [N/m] *)" in text


@pytest.mark.parametrize(("reference", "source", "expected"), [
    ("nowhere.py:step", GOOD, "no such file"),
    ("mine.py:other", GOOD, "mine.py has no function 'other'; its controllers: step"),
    ("mine.py", GOOD, "FILE.py:FUNCTION"),
    ("mine.py:step", GOOD.replace('@controller(P, S, setpoint="length", defaults={"k": 1.0, '
                                  '"band": "1 mm"},\n            dimensions={"k": "ratio", '
                                  '"band": "length"})\n', ""), "is not declared as a controller"),
    ("mine.py:step", GOOD + "\nraise RuntimeError('boom')\n", "mine.py:19: importing it "
     "failed: RuntimeError: boom"),
    ("mine.py:step", GOOD.replace("def step(p, s, i, o):", "def step(p, s, i, o) :-"),
     "mine.py:11: not valid Python"),
    ("mine.py:step", GOOD.replace('"band": "length"}', '"band": "lenght"}'),
     "unknown dimension 'lenght'"),
    ("mine.py:step", GOOD.replace('"band": "1 mm"', '"band": "1 N"'), "default band = '1 N'"),
    ("mine.py:step", GOOD.replace('defaults={"k": 1.0, ', 'defaults={'), "missing 'k'"),
])
def test_a_bad_controller_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      reference: str, source: str, expected: str) -> None:
    err = _error(_scenario(tmp_path, reference, source), capsys)
    assert "control.controller" in err and expected in err, err


@pytest.mark.parametrize(("body", "line", "what"), [
    ("    for k in range(3):\n        o[k] = 0.0\n", 18, "a for loop"),
    ("    o[O.duty] = np.sin(i[I.x])\n", 18, "call of np.sin"),
    ("    o[O.duty] = GAIN * i[I.x]\n", 18, "reads 'GAIN'"),
    ("    o[O.duty] = i[P.kp]\n", 18, "P has no slot 'kp'; its slots: k, band"),
    ("    p[P.k] = 2.0\n", 18, "read only"),
    ("    o[O.duty] = helper(i[I.x])\n", 24, "in helper: a while loop"),
])
def test_a_step_outside_the_subset_is_refused_at_load(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str],
                                                      body: str, line: int, what: str) -> None:
    source = GOOD.replace('    s[S.last] = e\n', '    s[S.last] = e\n' + body) + (
        "\nGAIN = 2.0\n\n\ndef helper(x):\n    while x > 0.0:\n        x = x - 1.0\n"
        "    return x\n")
    err = _error(_scenario(tmp_path, "mine.py:step", source), capsys)
    assert f"{tmp_path / 'mine.py'}:{line}: in " in err and what in err, err
    assert "docs/control.md" in err


def test_an_edited_file_is_read_again(tmp_path: Path) -> None:
    path = _scenario(tmp_path, "mine.py:step")
    assert load(path).control.spec.defaults["k"] == 1.0  # type: ignore[union-attr]
    module = tmp_path / "mine.py"
    module.write_text(module.read_text().replace('"k": 1.0', '"k": 2.0'))
    import os

    stat = module.stat()
    os.utime(module, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert load(path).control.spec.defaults["k"] == 2.0  # type: ignore[union-attr]


def test_the_decorator_returns_the_step_itself() -> None:
    P, S = slots("a"), slots("b")

    def step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        o[O.command_A] = p[P.a]

    declared = controller(P, S, setpoint="none", defaults={"a": 1.0},
                          dimensions={"a": "count"})(step)
    assert declared is step and spec_of(step).params == ("a",)  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="params must be slots"):
        controller(("a",), S, setpoint="none", defaults={}, dimensions={})(step)
    with pytest.raises(ValueError, match="arrangement 'triple'"):
        controller(P, S, setpoint="none", defaults={"a": 1.0}, dimensions={"a": "count"},
                   arrangement="triple")(step)
    with pytest.raises(ValueError, match="only the plant's"):
        controller(P, S, setpoint="none", defaults={"a": None}, dimensions={"a": "count"})(step)


def test_input_error_names_the_file(tmp_path: Path) -> None:
    path = _scenario(tmp_path, "nowhere.py:step")
    with pytest.raises(InputError) as info:
        load(path)
    assert str(path) in str(info.value) and str(tmp_path / "nowhere.py") in str(info.value)


def test_every_step_compiles_with_numba_and_computes_the_same() -> None:
    """What the compiled loop needs of a controller: the loop's own compiled_step (its
    module's helpers compiled with it, the slots frozen into literals) gives Python's
    outputs and states, scan for scan."""
    from pneumo.control.compiled import compiled_step

    specs = [*CONTROLLERS.values(), load(SCENARIO).control.spec]  # type: ignore[union-attr]
    rng = np.random.default_rng(5)
    for spec in specs:
        fast = compiled_step(spec.step)
        assert fast is not spec.step and fast is compiled_step(spec.step)  # compiled once
        p = np.array([1.0 if v is None else v for v in spec.defaults.values()])
        s_py, s_nb = np.zeros(len(spec.states)), np.zeros(len(spec.states))
        varied = False
        for k in range(200):
            i = rng.normal(size=9) * [1, 0, 0.1, 3e5, 3e5, 3e5, 0.1, 1, 1]
            i += [0, 0, 0.2, 4e5, 4e5, 6e5, 0.2, 0, 0]
            i[I.t], i[I.dt] = k * 1e-3, 1e-3
            i[I.limit_retracted], i[I.limit_extended] = float(i[7] > 0.5), float(i[8] > 0.5)
            o_py, o_nb = np.zeros(3), np.zeros(3)
            spec.step(p, s_py, i, o_py)
            fast(p, s_nb, i, o_nb)
            assert np.array_equal(o_py, o_nb) and np.array_equal(s_py, s_nb), (spec.name, k)
            varied = varied or bool(np.any(o_py != 0.0))
        assert varied, spec.name  # the outputs compared are not all zero: the check can fail


BLOCKS = '''
import numpy as np
from pneumo.control import I, O, controller, slots
from pneumo.control.blocks import filtered_rate, pressure_force

P = slots("k", "tau", "A_cap", "A_ann", "A_rod", "p0")
S = slots("x_prev", "v", "f_prev", "f_rate", "init")


@controller(P, S, setpoint="length", dimensions={"k": "ratio", "tau": "time",
            "A_cap": "area", "A_ann": "area", "A_rod": "area", "p0": "pressure"},
            defaults={"k": 1.0, "tau": "5 ms", "A_cap": None, "A_ann": None, "A_rod": None,
                      "p0": None})
def step(p, s, i, o):
    """Extend below the set-point, the duty from the speed and force rates."""
    first = s[S.init] == 0.0
    s[S.init] = 1.0
    v = filtered_rate(s, S.x_prev, S.v, i[I.x], first, p[P.tau], i[I.dt])
    f = pressure_force(i[I.pA], i[I.pB], p[P.A_cap], p[P.A_ann], p[P.p0], p[P.A_rod])
    f_rate = filtered_rate(s, S.f_prev, S.f_rate, f, first, p[P.tau], i[I.dt])
    e = p[P.k] * (i[I.setpoint] - i[I.x]) - 0.01 * v - 1e-9 * f_rate
    o[O.command_A] = 1.0 if e > 1e-3 else (-1.0 if e < -1e-3 else 0.0)
    o[O.command_B] = 0.0
    o[O.duty] = 1.0
'''


def test_a_step_may_call_the_shared_blocks(tmp_path: Path) -> None:
    """The one rule of what a step may call (``step_helper``): the shared blocks of
    pneumo.control.blocks are helpers for the exporter, the compiled step and single
    precision alike, each state kept by its slot."""
    pytest.importorskip("numba")
    from pneumo.control.compiled import compiled_step
    from pneumo.control.flatten import flatten
    from pneumo.control.precision import single_precision

    sim = load(_scenario(tmp_path, "mine.py:step", BLOCKS))
    assert sim.control is not None
    step, params = sim.control.spec.step, sim.control.params
    flat = flatten(step)  # inlined: the blocks' bodies, under the step's names
    calls = {ast.unparse(node.func) for statement in flat.body for node in ast.walk(statement)
             if isinstance(node, ast.Call)}
    assert calls <= {"abs", "min", "max", "sqrt", "exp"}
    assert any(ast.unparse(st).startswith("filtered_rate1_") for st in flat.body)
    fast, single = compiled_step(step), single_precision(step)
    rng = np.random.default_rng(3)
    s_py, s_nb, s_32 = (np.zeros(5), np.zeros(5), np.zeros(5, dtype=np.float32))
    rates = []
    for k in range(50):
        i = np.array([k * 1e-3, 1e-3, 0.1 + 1e-3 * k, 4e5, 3e5, 6e5, 0.2, 0.0, 0.0])
        i[3] += rng.normal() * 1e4
        o_py, o_nb, o_32 = np.zeros(3), np.zeros(3), np.zeros(3, dtype=np.float32)
        step(params, s_py, i, o_py)
        fast(params, s_nb, i, o_nb)
        single(params.astype(np.float32), s_32, i.astype(np.float32), o_32)
        assert np.array_equal(o_py, o_nb) and np.array_equal(s_py, s_nb), k
        assert np.allclose(s_32, s_py, rtol=1e-3, atol=1e-2), k
        rates.append(s_py[3])
    # the speed estimate converges on the 1 m/s ramp (filtered_rate's own closed form)
    assert s_py[1] == pytest.approx(1.0, rel=1e-3)
    assert any(r != 0.0 for r in rates)


def test_a_function_of_another_module_is_no_helper(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """A function imported from elsewhere that is not a block is refused at load, in one
    line naming it (the compiler and single precision would leave it alone)."""
    from pneumo.control.interface import step_helper

    source = GOOD.replace("import numpy as np\n",
                          "import numpy as np\nfrom pneumo.control.sensing import quantise\n"
                          ).replace("    s[S.last] = e\n",
                                    "    s[S.last] = e\n    q = quantise(e, 0.1)\n")
    err = _error(_scenario(tmp_path, "mine.py:step", source), capsys)
    assert "quantise" in err and "block" in err, err
    import pneumo.control.blocks as blocks
    import pneumo.control.servo as servo

    assert step_helper(vars(servo), "filtered_rate") is blocks.filtered_rate
    assert step_helper(vars(servo), "position_servo_step") is servo.position_servo_step
    assert step_helper(vars(servo), "math") is None
    assert step_helper(vars(blocks), "block") is None  # another module's, no block
