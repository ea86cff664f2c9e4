"""Issue 4's control targets: run every target's grid and print the table.

Runs the examples in ``examples/control/`` with ``--set``-style overrides through
``pneumo.load(path, overrides)``, checks each target, prints a markdown table
(target, conditions, measured, bound, met/missed) and writes the figures
``docs/img/control_*.png`` (position, chamber pressures and valve commands over time)
for one run per controller.  Every run keeps the examples' non-idealities: valve
switching 5 ms after a 1 ms solenoid delay, 1 ms scan, position resolution 0.01 mm
with noise, 12-bit pressure sensors.

Usage::

    PYTHONPATH=src python benchmarks/bench_control.py [--no-plots] [--only position,speed]

Every position controller is run from rest in mid-stroke (50 mm, pressures in
balance) and from both end stops (the chambers at the pressures a stroke leaves
there: the driving chamber at the supply, the other at ambient), steps away from the
stop; from an end stop the 200 mm settling row also gives the time the valve held
fully open takes to reach the band, which no controller of that valve can beat.  The
robustness corners are run from the same three starts.

Two worker processes (``ProcessPoolExecutor(2)``); about 70 s on two cores with the
compiled loop (``--only position,robustness --no-plots``: about 50 s; the first run
in a fresh checkout also compiles the kernel, about a minute more).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402

EX = ROOT / "examples" / "control"
IMG = ROOT / "docs" / "img"

#: the seed cylinder's nominal friction (examples): Coulomb, static [N], viscous [N s/m]
FRICTION = (40.0, 60.0, 100.0)
#: rest position of the position steps [mm]; pressures of the examples are in balance
START_MM = 50.0
#: the starts of the position steps: name -> (x0 [mm], pA0, pB0, direction of the
#: steps, run length [s]).  At an end stop the chambers hold the pressures the last
#: stroke left (the valve held open, then centred): the driving chamber at the supply,
#: the other at ambient; the steps go away from the stop.  From an end stop the run
#: is longer: the chamber at ambient must fill (or the one at the supply empty)
#: before the piston breaks away.
STARTS = {"mid-stroke": (START_MM, "4 bar abs", "4.76 bar abs", 1.0, 1.2),
          "retracted end stop": (0.0, "1 bar abs", "7 bar abs", 1.0, 1.6),
          "extended end stop": (400.0, "7 bar abs", "1 bar abs", -1.0, 1.6)}


def _sp(value: str, t: float = 0.0) -> str:
    return f'control.setpoint=[{{t={t:g}, value="{value}"}}]'


def _friction(scale: float) -> list[str]:
    c, s, v = (f * scale for f in FRICTION)
    return [f'components.load.coulomb="{c:g} N"', f'components.load.static="{s:g} N"',
            f'components.load.viscous="{v:g} N s/m"']


# ----------------------------------------------------------------------------- runs
def _position_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    name, ov = args
    r = pneumo.load(EX / name, ov).run()
    m = r.metrics()
    return {k: m.get(k) for k in ("sse_mm", "overshoot_mm", "settling_s", "rise_s")}


def _speed_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    name, ov = args
    r = pneumo.load(EX / name, ov).run()
    m = r.metrics()
    return {"speed_error_pct": m.get("speed_error_pct"), "air_nl": m.get("air_nl")}


def _force_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    name, ov = args
    r = pneumo.load(EX / name, ov).run()
    t = r.t
    f = r["cylinder.F_pA"] - r["cylinder.F_pB"] - r["cylinder.F_atm"]
    sp = r["control.setpoint"]
    target = float(sp[-1])
    dev = np.abs(f - target) / abs(target)
    late = t >= t[0] + 0.7 * (t[-1] - t[0])
    t_step = float(t[np.nonzero(np.diff(sp) != 0.0)[0][-1] + 1])
    outside = np.nonzero((dev > 0.02) & (t >= t_step))[0]
    settle = None if outside.size and outside[-1] + 1 >= t.size else (
        float(t[outside[-1] + 1]) - t_step if outside.size else 0.0)
    return {"force_error_pct": float(np.max(dev[late])) * 100.0, "settling_s": settle}


def _disturbance_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    name, ov = args
    r = pneumo.load(EX / name, [*DISTURBANCE, *ov]).run()
    t, x = r.t, r["cylinder.x"]
    before = float(np.interp(T_LOAD - 1e-3, t, x))
    after = t >= T_LOAD
    return {"peak_mm": float(np.max(np.abs(x[after] - before))) * 1e3,
            "sse_mm": r.metrics().get("sse_mm")}


#: the load step of the stiffness comparison: late enough that both runs have settled
T_LOAD = 1.5
DISTURBANCE = [f'control.disturbance=[{{t={T_LOAD:g}, value="200 N"}}]',
               'simulation.t_end="2.5 s"']


def _meter_out_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    """Speed over the middle 80 % of the stroke of a meter-out run: mean, min, max."""
    path, ov = args
    r = pneumo.load(path, ov).run()
    x, v = r["cylinder.x"], r["cylinder.v"]
    stroke = 0.4
    mid = (x >= 0.1 * stroke) & (x <= 0.9 * stroke) & (v > 0)
    mean = float(np.mean(v[mid]))
    return {"mean": mean, "min": float(np.min(v[mid])), "max": float(np.max(v[mid])),
            "dev_pct": float(np.max(np.abs(v[mid] - mean))) / mean * 100.0,
            "air_nl": float(r.metrics().get("air_nl") or 0.0)}


def _grid(fn: Callable[[tuple[str, list[str]]], dict[str, Any]],
          jobs: list[tuple[str, list[str]]]) -> list[dict[str, Any]]:
    with ProcessPoolExecutor(2) as ex:
        return list(ex.map(fn, jobs))


# ----------------------------------------------------------------------------- targets
#: target, conditions, measured, bound, met (None: a comparison, no bound)
Row = tuple[str, str, str, str, bool | None]


def _fmt(v: float | None, unit: str, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g} {unit}"


def _start(start: str) -> list[str]:
    """The overrides that put the piston at rest at ``start`` (a key of STARTS)."""
    x0, pa, pb, _, t_end = STARTS[start]
    return [f'simulation.t_end="{t_end:g} s"', f'components.cylinder.x0="{x0:g} mm"',
            f'components.cylinder.pA0="{pa}"', f'components.cylinder.pB0="{pb}"']


def _target(start: str, step: float) -> str:
    x0, _, _, sign, _ = STARTS[start]
    return f"{x0 + sign * step:g} mm"


def _open_loop_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    """The valve held fully open from t = 0 (no controller): the first time the piston
    reaches the +-0.5 mm band of the target (it passes through it), a bound no
    controller of this valve can beat."""
    text, target_mm = args[0], float(args[1][0])
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "open_loop.toml"
        path.write_text(text)
        r = pneumo.load(path, args[1][1:]).run()
    x = r["cylinder.x"] * 1e3
    sign = 1.0 if target_mm > x[0] else -1.0
    near = np.nonzero((x - target_mm) * sign >= -0.5)[0]
    return {"t_band": float(r.t[near[0]]) if near.size else None}


def _open_loop_text(controller: str, start: str) -> str:
    """The example without its controller, the valve held towards the step's end."""
    text = (EX / f"{controller}.toml").read_text()
    text = text[:text.index("[control]")]
    way = "extend" if STARTS[start][3] > 0 else "retract"
    return text.replace('initial = "centre"', f'initial = "{way}"')


def position_rows(controller: str, start: str = "mid-stroke") -> list[Row]:
    """Steps of 1, 10, 100, 300 mm, 5 and 25 kg, 7 bar abs; 200 mm settling; all from
    rest at ``start`` (a key of STARTS)."""
    name = f"{controller}.toml"
    rows: list[Row] = []
    jobs, labels = [], []
    t_end = STARTS[start][4]
    for step in (1, 10, 100, 300, 200):
        for mass in (5, 25):
            jobs.append((name, [*_start(start), _sp(_target(start, step)),
                                f"components.load.mass={mass}"]))
            labels.append((step, mass))
    res = _grid(_position_run, jobs)
    bound: list[dict[str, Any]] = [{"t_band": None}] * 2
    if start != "mid-stroke":
        bound = _grid(_open_loop_run, [
            (_open_loop_text(controller, start),
             [_target(start, 200).split()[0], *_start(start)[1:],
              f"components.load.mass={mass}"]) for mass in (5, 25)])
    steps = [(lab, m) for lab, m in zip(labels, res, strict=True) if lab[0] != 200]
    sse = max(m["sse_mm"] for _, m in steps)
    worst = max(steps, key=lambda p: p[1]["sse_mm"])[0]
    rows.append((f"position ({controller}), from {start}: steady-state error",
                 f"steps 1/10/100/300 mm x 5/25 kg, 7 bar abs, {t_end:g} s runs (worst: "
                 f"{worst[0]} mm, {worst[1]} kg)", _fmt(sse, "mm"), "<= 0.1 mm", sse <= 0.1))
    ov = max(m["overshoot_mm"] or 0.0 for _, m in steps)
    worst = max(steps, key=lambda p: p[1]["overshoot_mm"] or 0.0)[0]
    rows.append((f"position ({controller}), from {start}: overshoot",
                 f"same 8 runs (worst: {worst[0]} mm, {worst[1]} kg)", _fmt(ov, "mm"),
                 "<= 1 mm", ov <= 1.0))
    settles = [(lab, m) for lab, m in zip(labels, res, strict=True) if lab[0] == 200]
    for (lab, m), b in zip(settles, bound, strict=True):
        s = m["settling_s"]
        held = ("" if b["t_band"] is None and start == "mid-stroke" else
                f" (valve held open: in the band at {_fmt(b['t_band'], 's')})")
        rows.append((f"position ({controller}), from {start}: settling +-0.5 mm",
                     f"200 mm step, {lab[1]} kg{held}", _fmt(s, "s"), "<= 0.6 s",
                     s is not None and s <= 0.6))
    return rows


def robustness_rows(controller: str, start: str = "mid-stroke") -> list[Row]:
    """One parameter set: 5 to 40 kg, 5 to 8 bar abs, friction +-50 %, 200 mm step
    from rest at ``start`` (at an end stop the driving chamber at that supply)."""
    name = f"{controller}.toml"
    jobs, labels = [], []
    t_end = 1.5 if start == "mid-stroke" else 2.0
    for mass in (5, 40):
        for supply in (5, 8):
            at = _start(start)[1:]
            if start != "mid-stroke":
                at = [o.replace('"7 bar abs"', f'"{supply} bar abs"') for o in at]
            for fr in (0.5, 1.5):
                jobs.append((name, [f'simulation.t_end="{t_end:g} s"', *at,
                                    _sp(_target(start, 200)), f"components.load.mass={mass}",
                                    f'components.supply.p="{supply} bar abs"', *_friction(fr)]))
                labels.append(f"{mass} kg, {supply} bar, friction x{fr:g}")
    res = _grid(_position_run, jobs)
    sse = [m["sse_mm"] for m in res]
    k = int(np.argmax(sse))
    return [(f"robustness ({controller}), from {start}: steady-state error",
             f"200 mm step, corners of 5-40 kg x 5-8 bar abs x friction +-50 % "
             f"({t_end:g} s runs, 8 runs; worst {labels[k]})", _fmt(sse[k], "mm"), "<= 0.2 mm",
             sse[k] <= 0.2)]


def pid_limit_rows() -> list[Row]:
    """position_pid's steady-state error without the seals' stiction (static friction
    = Coulomb, 40 N): what its 12 ms PWM period costs on the example's friction."""
    rows: list[Row] = []
    for start in STARTS:
        jobs = [("position_pid.toml", [*_start(start), _sp(_target(start, step)),
                                       f"components.load.mass={mass}",
                                       'components.load.static="40 N"'])
                for step in (1, 10, 100, 300, 200) for mass in (5, 25)]
        res = _grid(_position_run, jobs)
        sse = max(m["sse_mm"] for m in res)
        rows.append(("comparison: position_pid without stiction (static = Coulomb 40 N)",
                     f"from {start}, the same 10 runs (steps 1/10/100/300/200 mm x 5/25 kg)",
                     _fmt(sse, "mm steady-state error"), "-", None))
    return rows


def speed_rows(controller: str = "speed_pwm") -> list[Row]:
    """0.1 to 0.8 m/s x 5 and 25 kg, the whole stroke from the retracted end: the worst
    deviation over the middle 80 %; ``controller`` is the example run (speed_pwm: the
    on/off valve; speed_servo: the proportional valve)."""
    jobs, labels = [], []
    for v in (0.1, 0.3, 0.5, 0.8):
        for mass in (5, 25):
            t_end = 0.4 / v + 0.4  # the whole stroke
            jobs.append((f"{controller}.toml", [_sp(f"{v} m/s"), f"components.load.mass={mass}",
                                                f'simulation.t_end="{t_end:g} s"']))
            labels.append(f"{v} m/s, {mass} kg")
    res = _grid(_speed_run, jobs)
    err = [m["speed_error_pct"] if m["speed_error_pct"] is not None else np.inf for m in res]
    k = int(np.argmax(err))
    rows: list[Row] = [(f"speed ({controller}): worst deviation, middle 80 % of stroke",
                        f"0.1/0.3/0.5/0.8 m/s x 5/25 kg (worst {labels[k]})",
                        _fmt(err[k], "%"), "<= 5 %", err[k] <= 5.0)]
    for lab, e in zip(labels, err, strict=True):
        rows.append(("  speed run", lab, _fmt(e, "%"), "<= 5 %", e <= 5.0))
    return rows


def _pulse_run(args: tuple[str, list[str]]) -> dict[str, Any]:
    """One minimum pulse of the on/off valve: the force step and the speed it makes."""
    path, ov = args
    r = pneumo.load(path, ov).run()
    t, v = r.t, r["cylinder.v"]
    f = r["cylinder.F_pA"] - r["cylinder.F_pB"] - r["cylinder.F_atm"]
    before = t < PULSE_T
    # the force step once the spool has closed again (the piston has hardly moved yet)
    df = float(np.interp(PULSE_T + 0.006, t, f) - f[before][-1])
    return {"dF": df, "dv": float(np.max(np.abs(v - v[before][-1]))),
            "dm": float(np.trapezoid(r["valve.P_A.qm"], t))}


#: the time of the minimum pulse of the pulse scenario [s]
PULSE_T = 0.05
PULSE = """# one minimum pulse of speed_pwm's valve, written by benchmarks/bench_control.py
[scenario]
name = "min_pulse"
description = "One 1 ms pulse of the 5/3 closed-centre valve C 4 on the seed's cylinder"
[simulation]
t_end = "0.3 s"
[ambient]
p = "1 bar abs"
T = "20 degC"
[components.supply]
type = "source"
p = "7 bar abs"
[components.exhaust]
type = "ambient"
[components.valve]
type = "valve_5_3_closed"
switching_time = "5 ms"
flow = { C = "4 dm^3/(s bar)", b = 0.3 }
[components.cylinder]
type = "cylinder"
bore = "80 mm"
rod = "36 mm"
stroke = "400 mm"
dead_volume_A = "50 cm^3"
dead_volume_B = "50 cm^3"
x0 = "X0"
pA0 = "PA0"
pB0 = "PB0"
[components.load]
# sliding: the Coulomb force is constant and does not act on the oscillation
type = "load"
mass = "5 kg"
coulomb = "0 N"
static = "0 N"
viscous = "100 N s/m"
[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "cylinder.A"],
    ["valve.B", "cylinder.B"],
    ["valve.RA", "valve.RB", "exhaust"],
    ["cylinder.rod", "load.rod"],
]
[schedule.valve]
initial = "centre"
switch = [{ t = "TON s", position = "extend" }, { t = "TOFF s", position = "centre" }]
"""


def speed_pulse_rows(tmp: Path) -> list[Row]:
    """The on/off limit of speed_pwm: the force and speed step of one minimum pulse (one
    1 ms scan: the spool opens to 20 % of its 5 ms travel and closes), the piston
    sliding at 40, 200 and 360 mm (the ends of the measured middle and its centre),
    chambers at 4 bar abs in A and in balance in B, 5 and 25 kg."""
    a_cap, a_ann, a_rod = np.pi * 0.04**2, np.pi * (0.04**2 - 0.018**2), np.pi * 0.018**2
    jobs, labels = [], []
    pb = (4e5 * a_cap - 1e5 * a_rod) / a_ann
    # the pulse of a 1 ms scan at both ends of the middle and at its centre, and of a
    # 0.5 ms scan (10 % opening) at the centre
    for x_mm, width in ((40, 1.0), (200, 1.0), (360, 1.0), (200, 0.5)):
        doc = (PULSE.replace("X0", f"{x_mm} mm").replace("PA0", "4 bar abs")
               .replace("PB0", f"{pb / 1e5:.4f} bar abs").replace("TON", f"{PULSE_T:g}")
               .replace("TOFF", f"{PULSE_T + width * 1e-3:g}"))
        path = tmp / f"min_pulse_{x_mm}_{width:g}.toml"
        path.write_text(doc)
        for mass in (5, 25):
            jobs.append((str(path), [f"components.load.mass={mass}"]))
            labels.append((x_mm, width, mass))
    res = _grid(_pulse_run, jobs)
    rows: list[Row] = []
    for (x_mm, width, mass), m in zip(labels, res, strict=True):
        rows.append((f"speed (on/off limit): one minimum pulse, {width:g} ms scan "
                     f"({width * 20:g} % opening)",
                     f"C 4 valve, at {x_mm} mm, {mass} kg, sliding; {m['dm'] * 1e6:.3g} mg of "
                     f"air, force step {m['dF']:.3g} N", f"speed step {m['dv'] * 1e3:.3g} mm/s",
                     "+-5 % of 0.1 m/s = 5 mm/s", None))
    return rows


def force_rows(controller: str = "force") -> list[Row]:
    """600 N, then a step to 200, 1000 or 2000 N at 0.8 s (1.5 s runs): the deviation
    over the last 30 % and the settling to +-2 % from the step; ``controller`` is the
    example run (force: on/off valves; force_servo: the proportional valve;
    force_regulated: a proportional pressure regulator per chamber)."""
    jobs, labels = [], []
    for f in (200, 1000, 2000):
        # press with 600 N, then the force step at 0.8 s (settling counted from it)
        jobs.append((f"{controller}.toml", [f'control.setpoint=[{{t=0, value="600 N"}}, '
                                            f'{{t=0.8, value="{f} N"}}]',
                                            'simulation.t_end="1.5 s"']))
        labels.append(f)
    res = _grid(_force_run, jobs)
    err = max(m["force_error_pct"] for m in res)
    k = int(np.argmax([m["force_error_pct"] for m in res]))
    settle = [m["settling_s"] for m in res]
    worst = None if any(s is None for s in settle) else max(settle)
    each = ", ".join(f"{f} N {_fmt(s, 's')}" for f, s in zip(labels, settle, strict=True))
    return [(f"force ({controller}): deviation, last 30 % of the run",
             f"steps 600 N -> 200/1000/2000 N at 0.8 s on the stiff spring "
             f"(worst {labels[k]} N)", _fmt(err, "%"), "<= 2 %", err <= 2.0),
            (f"force ({controller}): settled within +-2 %", f"same 3 runs, from the step "
             f"({each})", _fmt(worst, "s"), "<= 0.2 s", worst is not None and worst <= 0.2)]


def dual_rows() -> tuple[list[Row], dict[str, Any]]:
    """Dual vs single chamber, the same gains: a 200 N load step while holding 200 mm,
    without a preload (the example's load) and against a 150 N preload."""
    preload = ['components.load.force="150 N"',
               f'control.disturbance=[{{t={T_LOAD:g}, value="200 N"}}]']
    jobs = [("dual_pressure.toml", []), ("dual_pressure.toml", ["control.gains.single=1"]),
            ("dual_pressure.toml", preload),
            ("dual_pressure.toml", [*preload, "control.gains.single=1"])]
    dual, single, dual_p, single_p = _grid(_disturbance_run, jobs)
    rows: list[Row] = []
    for label, d, s in (("no preload", dual, single), ("150 N preload", dual_p, single_p)):
        ratio = d["peak_mm"] / s["peak_mm"]
        rows.append((f"dual pressure: peak deviation, 200 N load step at {T_LOAD:g} s",
                     f"holding 200 mm, {label}; dual {d['peak_mm']:.3g} mm vs single "
                     f"chamber {s['peak_mm']:.3g} mm (error at 2.5 s {d['sse_mm']:.2g} / "
                     f"{s['sse_mm']:.2g} mm)", f"ratio {ratio:.3g}", "<= 0.5", ratio <= 0.5))
    return rows, {"dual": dual, "single": single, "dual_preload": dual_p,
                  "single_preload": single_p}


def dual_overshoot_rows() -> list[Row]:
    """The dual_pressure example's overshoot (from the end stop to 200 mm, before its
    load step at 1 s), at 5, 15 and 25 kg."""
    jobs = [("dual_pressure.toml", ['simulation.t_end="1 s"', f"components.load.mass={m}"])
            for m in (5, 15, 25)]
    res = _grid(_position_run, jobs)
    each = ", ".join(f"{m} kg {r['overshoot_mm']:.2g} mm" for m, r in zip((5, 15, 25), res,
                                                                        strict=True))
    ov = res[0]["overshoot_mm"]
    return [("dual pressure: overshoot", f"the example, end stop -> 200 mm, 5 kg (by mass: "
             f"{each})", _fmt(ov, "mm"), "<= 1 mm", ov <= 1.0)]


METER_OUT = """# meter-out on the seed's cylinder, written by benchmarks/bench_control.py
[scenario]
name = "meter_out_seed"
description = "Meter-out speed control of the seed's cylinder, 80/36 x 400 mm"
[simulation]
t_end = "2 s"
[ambient]
p = "1 bar abs"
T = "20 degC"
[components.supply]
type = "source"
p = "7 bar abs"
[components.exhaust]
type = "ambient"
[components.valve]
type = "valve_5_2"
switching_time = "5 ms"
flow = { C = "4 dm^3/(s bar)", b = 0.3 }
[components.line_A]
type = "pipe"
diameter = "8 mm"
length = "0.5 m"
[components.line_B]
type = "pipe"
diameter = "8 mm"
length = "0.5 m"
p_initial = "7 bar abs"
[components.fc_A]
type = "flow_control"
throttle = { C = "THROTTLE", b = 0.3 }
check = { C = "4 dm^3/(s bar)", b = 0.3, cracking = "0.2 bar" }
[components.fc_B]
type = "flow_control"
throttle = { C = "THROTTLE", b = 0.3 }
check = { C = "4 dm^3/(s bar)", b = 0.3, cracking = "0.2 bar" }
[components.cylinder]
type = "cylinder"
bore = "80 mm"
rod = "36 mm"
stroke = "400 mm"
dead_volume_A = "50 cm^3"
dead_volume_B = "50 cm^3"
pB0 = "7 bar abs"
[components.load]
type = "load"
mass = "5 kg"
coulomb = "40 N"
static = "60 N"
viscous = "100 N s/m"
[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "line_A.a"],
    ["line_A.b", "fc_A.in"],
    ["fc_A.out", "cylinder.A"],
    ["valve.B", "line_B.a"],
    ["line_B.b", "fc_B.in"],
    ["fc_B.out", "cylinder.B"],
    ["valve.RA", "valve.RB", "exhaust"],
    ["cylinder.rod", "load.rod"],
]
[schedule.valve]
initial = "retract"
switch = [{ t = "0.05 s", position = "extend" }]
"""


def meter_out_rows(tmp: Path) -> list[Row]:
    """Meter-out throttling (throttle sized for about 0.3 m/s) vs the speed controller
    at 0.3 m/s, 5 and 25 kg: worst deviation over the middle 80 % of the stroke."""
    path = tmp / "meter_out_seed.toml"
    path.write_text(METER_OUT.replace("THROTTLE", "1.1 dm^3/(s bar)"))
    jobs = [(str(path), [f"components.load.mass={m}"]) for m in (5, 25)]
    res = _grid(_meter_out_run, jobs)
    pwm = _grid(_speed_run, [("speed_pwm.toml", [_sp("0.3 m/s"), f"components.load.mass={m}",
                                                 'simulation.t_end="2 s"']) for m in (5, 25)])
    rows: list[Row] = []
    for m, r, q in zip((5, 25), res, pwm, strict=True):
        rows.append(("comparison: meter-out, throttles C 1.1 dm^3/(s bar), 5/2 valve",
                     f"{m} kg; mean {r['mean']:.3f} m/s (min {r['min']:.3f}, max "
                     f"{r['max']:.3f}), {r['air_nl']:.2f} NL",
                     f"+-{r['dev_pct']:.3g} % about its mean", "-", None))
        rows.append(("comparison: speed_pwm at 0.3 m/s", f"{m} kg, {q['air_nl']:.2f} NL",
                     _fmt(q["speed_error_pct"], "% from the set-point"), "-", None))
    return rows


# ----------------------------------------------------------------------------- plots
def plot_runs() -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [("position_bang_bang", "position_bang_bang.toml", []),
            ("position_pid", "position_pid.toml", []),
            ("speed_pwm", "speed_pwm.toml", []),
            ("force", "force.toml", []),
            ("dual_pressure", "dual_pressure.toml", []),
            ("dual_pressure_single", "dual_pressure.toml", ["control.gains.single=1"]),
            ("sequencer", "sequencer.toml", []),
            ("speed_servo", "speed_servo.toml", []),
            ("force_servo", "force_servo.toml", []),
            # issue 17: 10 mm up from the retracted end stop, with and without the
            # end-stop schedule
            ("position_bang_bang_end_stop", "position_bang_bang.toml",
             [*_start("retracted end stop")[1:], _sp("10 mm"), 'simulation.t_end="0.6 s"']),
            ("position_bang_bang_end_stop_unscheduled", "position_bang_bang.toml",
             [*_start("retracted end stop")[1:], _sp("10 mm"), 'simulation.t_end="0.6 s"',
              "control.gains.x_sched=0"])]
    written = []
    for tag, name, ov in runs:
        r = pneumo.load(EX / name, ov).run()
        t = r.t
        fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True,
                               gridspec_kw={"height_ratios": [2, 1.5, 1]})
        ax[0].plot(t, r["cylinder.x"] * 1e3, label="position")
        sp = r["control.setpoint"]
        if r.info.get("setpoint_dimension") == "length":
            ax[0].step(t, sp * 1e3, "--", where="post", label="set-point")
            ax[0].set_ylabel("position [mm]")
        elif r.info.get("setpoint_dimension") == "force":
            f = r["cylinder.F_pA"] - r["cylinder.F_pB"] - r["cylinder.F_atm"]
            ax0b = ax[0].twinx()
            ax0b.plot(t, f, "C2", label="pneumatic force")
            ax0b.step(t, sp, "C3--", where="post", label="force set-point")
            ax0b.set_ylabel("force [N]")
            ax0b.legend(loc="lower right")
            ax[0].set_ylabel("position [mm]")
        else:
            ax0b = ax[0].twinx()
            ax0b.plot(t, r["cylinder.v"], "C2", lw=0.8, label="speed")
            ax0b.step(t, sp, "C3--", where="post", label="speed set-point")
            ax0b.set_ylabel("speed [m/s]")
            ax0b.legend(loc="lower right")
            ax[0].set_ylabel("position [mm]")
        ax[0].legend(loc="upper left")
        ax[0].set_title(f"{r.info.get('scenario', tag)}: {tag}")
        ax[1].plot(t, r["cylinder.A.p"] / 1e5, label="chamber A")
        ax[1].plot(t, r["cylinder.B.p"] / 1e5, label="chamber B")
        ax[1].set_ylabel("pressure [bar abs]")
        ax[1].legend(loc="upper right")
        ax[2].step(t, r["control.command_A"], where="post", label="command A")
        if np.any(r["control.command_B"] != 0):
            ax[2].step(t, r["control.command_B"] + 0.03, where="post", label="command B")
        if r["control.duty"].min() < 1.0:
            ax[2].step(t, r["control.duty"], where="post", lw=0.8, label="PWM duty")
        continuous = np.unique(r["control.command_A"]).size > 3  # a proportional valve
        ax[2].set_ylabel("spool command\n[-1 to 1]" if continuous
                         else "valve command\n[+1 / 0 / -1]")
        ax[2].set_xlabel("time [s]")
        ax[2].legend(loc="upper right")
        for a in ax:
            a.grid(True, alpha=0.3)
        fig.tight_layout()
        out = IMG / f"control_{tag}.png"
        fig.savefig(out, dpi=90)
        plt.close(fig)
        written.append(str(out.relative_to(ROOT)))
    return written


# ----------------------------------------------------------------------------- main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-plots", action="store_true", help="skip docs/img/control_*.png")
    ap.add_argument("--only", default="position,robustness,speed,force,dual,meter_out",
                    help="comma-separated groups to run")
    args = ap.parse_args()
    groups = set(args.only.split(","))
    t0 = time.perf_counter()
    rows: list[Row] = []
    extra: list[str] = []
    if "position" in groups:
        for c in ("position_bang_bang", "position_pid"):
            for start in STARTS:
                rows += position_rows(c, start)
        rows += pid_limit_rows()
    if "robustness" in groups:
        for c in ("position_bang_bang", "position_pid"):
            for start in STARTS:
                rows += robustness_rows(c, start)
    if "speed" in groups:
        rows += speed_rows("speed_pwm")
        rows += speed_rows("speed_servo")
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            rows += speed_pulse_rows(Path(tmp))
    if "force" in groups:
        rows += force_rows("force")
        rows += force_rows("force_servo")
        rows += force_rows("force_regulated")
    if "dual" in groups:
        rows += dual_overshoot_rows()
        r, info = dual_rows()
        rows += r
        extra.append(f"dual pressure: {info}")
    if "meter_out" in groups:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            rows += meter_out_rows(Path(tmp))
    print("| target | conditions | measured | bound | met |")
    print("|---|---|---|---|---|")
    for target, cond, meas, bound, ok in rows:
        met = "-" if ok is None else ("met" if ok else "missed")
        print(f"| {target} | {cond} | {meas} | {bound} | {met} |")
    for line in extra:
        print()
        print(line)
    if not args.no_plots:
        print()
        for p in plot_runs():
            print("wrote", p)
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
