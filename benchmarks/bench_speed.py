"""The benchmark of record: the plant step against its two anchors, measured in one run.

Prints one table (Markdown) of, warm medians and first runs apart:

* S1 (1 s), against the compiled limit: S1's equations written here once as a numba
  ``cfunc`` and integrated by LSODA from ``numbalsoda`` with no Python in the loop, the
  event times (break-away, end stop) given;
* paper (2 s), with its accepted and rejected steps and evaluations per attempted step;
* paper_long_lines (2 s);
* position_bang_bang, the compiled closed loop, 2 s at a 1 ms scan;
* 400 closed-loop 2 s runs of position_bang_bang (load mass 5 to 40 kg) through
  ``pneumo sweep --workers 2``, in a fresh process as a user runs it;

each as a ratio to the anchor its target names: the compiled limit for S1, and for
the others a plain scipy script of S1 (``solve_ivp``, LSODA, rtol 1e-6, with events for
the break-away and the end stop), also written here once.  Both anchors are checked
against pneumo's S1 figures before they are timed.

The compiled limit needs numbalsoda, which builds from source with gfortran (not in
CI): ``apt-get install gfortran; pip install numbalsoda`` (or ``pip install
-e .[bench]``).  Without it that anchor's row says so and S1's ratio is left out.

Usage::

    PYTHONPATH=src python benchmarks/bench_speed.py [--repeat 15] [--runs 400]
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402

BANG_BANG = ROOT / "examples" / "control" / "position_bang_bang.toml"

# --------------------------------------------------------------------------- S1, by hand
# The common reference case (shared/benchmarks/README.md, examples/reference/S1.toml):
# a 5/2 valve in "extend" from t = 0, ISO 6358 paths C = 4 dm^3/(s bar), b = 0.3,
# m = 0.5, a straight line above r = 0.999; adiabatic chambers; an 80/36 x 400 mm
# cylinder, 5 kg, Coulomb and static friction 40 N; inelastic end stops.
R_GAS, GAMMA = 287.05, 1.4
P_AMB, T_AMB, P_SUPPLY, T_SUPPLY = 1.0e5, 293.15, 7.0e5, 293.15
C_VALVE, B_VALVE, RHO0, T_REF, R_LAMINAR = 4.0e-8, 0.3, 1.185, 293.15, 0.999
A_CAP = math.pi * 0.080**2 / 4.0
A_ANN = math.pi * (0.080**2 - 0.036**2) / 4.0
A_ROD = math.pi * 0.036**2 / 4.0
STROKE, V_DEAD, MASS, F_COULOMB, F_STATIC = 0.400, 5.0e-5, 5.0, 40.0, 40.0
#: states: p_A [bar], m_A [g], p_B [bar], m_B [g], x [m], v [m/s]; scaled so that one
#: absolute tolerance serves all (numbalsoda takes a single one)
SCALE = np.array([1e5, 1e-3, 1e5, 1e-3, 1.0, 1.0])
RTOL, ATOL = 1e-6, 1e-9


def s1_initial() -> np.ndarray:
    """S1's initial state, scaled: A at ambient, B at supply pressure, at rest at x = 0."""
    mA = P_AMB * V_DEAD / (R_GAS * T_AMB)
    mB = P_SUPPLY * (V_DEAD + A_ANN * STROKE) / (R_GAS * T_SUPPLY)
    return np.array([P_AMB, mA, P_SUPPLY, mB, 0.0, 0.0]) / SCALE


def iso_flow(p_up: float, T_up: float, p_down: float) -> float:
    """ISO 6358 mass flow [kg/s] of the valve's paths, p_up >= p_down."""
    r = p_down / p_up
    if r <= B_VALVE:
        phi = 1.0
    elif r <= R_LAMINAR:
        s = (r - B_VALVE) / (1.0 - B_VALVE)
        phi = math.sqrt(1.0 - s * s)
    else:
        s = (R_LAMINAR - B_VALVE) / (1.0 - B_VALVE)
        phi = math.sqrt(1.0 - s * s) * (1.0 - r) / (1.0 - R_LAMINAR)
    return C_VALVE * p_up * RHO0 * math.sqrt(T_REF / T_up) * phi


def s1_rhs(y: np.ndarray, dy: np.ndarray, sliding: float) -> None:
    """S1's scaled state derivatives: mass and energy of each chamber, the piston."""
    pA, mA, pB, mB = y[0] * 1e5, y[1] * 1e-3, y[2] * 1e5, y[3] * 1e-3
    x, v = y[4], y[5]
    VA, VB = V_DEAD + A_CAP * x, V_DEAD + A_ANN * (STROKE - x)
    dVA, dVB = A_CAP * v, -A_ANN * v
    TA, TB = pA * VA / (mA * R_GAS), pB * VB / (mB * R_GAS)
    # supply to A, B to the exhaust; either way, the gas at the temperature it leaves
    if pA <= P_SUPPLY:
        qA, TqA = iso_flow(P_SUPPLY, T_SUPPLY, pA), T_SUPPLY
    else:
        qA, TqA = -iso_flow(pA, TA, P_SUPPLY), TA
    if pB >= P_AMB:
        qB, TqB = iso_flow(pB, TB, P_AMB), TB
    else:
        qB, TqB = -iso_flow(P_AMB, T_AMB, pB), T_AMB
    dy[0] = GAMMA * (R_GAS * TqA * qA - pA * dVA) / VA / 1e5
    dy[1] = qA * 1e3
    dy[2] = GAMMA * (-R_GAS * TqB * qB - pB * dVB) / VB / 1e5
    dy[3] = -qB * 1e3
    if sliding > 0.5:
        drive = pA * A_CAP - pB * A_ANN - P_AMB * A_ROD
        dy[4] = v
        dy[5] = (drive - math.copysign(F_COULOMB, v)) / MASS
    else:
        dy[4] = 0.0
        dy[5] = 0.0


def drive_force(y: np.ndarray) -> float:
    """Pressure force on the piston, friction aside [N]."""
    return y[0] * 1e5 * A_CAP - y[2] * 1e5 * A_ANN - P_AMB * A_ROD


def s1_scipy(t_end: float = 1.0) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """S1 by a plain scipy script: LSODA at rtol 1e-6 with events, restarted at each.

    Returns the output times (1 ms apart and the events), the scaled states and the
    event times (break-away, end stop or stop)."""
    from scipy.integrate import solve_ivp

    y, t, sliding, at_end = s1_initial(), 0.0, 0.0, False
    ts, ys, events = [np.array([0.0])], [y[:, None]], []
    while t < t_end:
        def rhs(_t: float, y: np.ndarray, s: float = sliding) -> np.ndarray:
            dy = np.empty(6)
            s1_rhs(y, dy, s)
            return dy

        if sliding:
            def stop(_t: float, y: np.ndarray) -> float:
                return y[4] - STROKE

            def stuck(_t: float, y: np.ndarray) -> float:
                return y[5]
            stop.terminal = stuck.terminal = True  # type: ignore[attr-defined]
            stop.direction, stuck.direction = 1.0, -1.0  # type: ignore[attr-defined]
            checks: list[Callable[[float, np.ndarray], float]] = [stop, stuck]
        else:
            def breakaway(_t: float, y: np.ndarray, end: bool = at_end) -> float:
                return (-drive_force(y) if end else drive_force(y)) - F_STATIC
            breakaway.terminal, breakaway.direction = True, 1.0  # type: ignore[attr-defined]
            checks = [breakaway]
        grid = np.arange(math.floor(t * 1e3) + 1, math.floor(t_end * 1e3 + 1e-9) + 1) * 1e-3
        sol = solve_ivp(rhs, (t, t_end), y, method="LSODA", rtol=RTOL, atol=ATOL,
                        t_eval=grid[grid > t], events=checks)
        ts.append(sol.t)
        ys.append(sol.y)
        if sol.status != 1:
            break
        hit = next(k for k, e in enumerate(sol.t_events) if e.size)
        t, y = float(sol.t_events[hit][0]), sol.y_events[hit][0].copy()
        events.append(t)
        ts.append(np.array([t]))
        ys.append(y[:, None])
        if sliding:
            at_end = hit == 0
            y[4] = STROKE if at_end else y[4]
            y[5] = 0.0
            sliding = 0.0
        else:
            sliding = 1.0
    return np.concatenate(ts), np.concatenate(ys, axis=1), events


def s1_compiled(events: list[float], t_end: float = 1.0) -> Callable[[], np.ndarray] | None:
    """S1's equations as a numba cfunc integrated by numbalsoda's LSODA between the
    given event times (no Python in the loop but the call per phase); None without
    numbalsoda."""
    try:
        import numbalsoda
    except ImportError:
        return None
    import types

    import numba

    # the same two functions compiled: the rhs's global iso_flow rebound to its compiled twin
    namespace = dict(globals(), iso_flow=numba.njit(iso_flow))
    rhs = numba.njit(types.FunctionType(s1_rhs.__code__, namespace, "s1_rhs"))

    @numba.cfunc(numbalsoda.lsoda_sig)
    def cf(t, u, du, p):
        y = numba.carray(u, (6,))
        dy = numba.carray(du, (6,))
        rhs(y, dy, p[0])

    address = cf.address
    lsoda = numbalsoda.lsoda
    bounds = [0.0, *events, t_end]
    grids = []
    for a, b in itertools.pairwise(bounds):
        inner = np.arange(math.floor(a * 1e3) + 1, math.floor(b * 1e3 - 1e-9) + 1) * 1e-3
        grids.append(np.concatenate([[a], inner[inner > a], [b]]))

    def run() -> np.ndarray:
        y = s1_initial()
        for k, grid in enumerate(grids):
            usol, _ = lsoda(address, y, grid, data=np.array([k % 2 * 1.0]), rtol=RTOL,
                             atol=ATOL)
            y = usol[-1].copy()
            if k % 2:  # the end stop: at rest there
                y[4], y[5] = STROKE, 0.0
        return y

    return run


def anchor_figures(y_end: np.ndarray) -> tuple[float, float]:
    """Chamber temperatures at the end [K] from a scaled state."""
    VA, VB = V_DEAD + A_CAP * y_end[4], V_DEAD + A_ANN * (STROKE - y_end[4])
    return (y_end[0] * 1e5 * VA / (y_end[1] * 1e-3 * R_GAS),
            y_end[2] * 1e5 * VB / (y_end[3] * 1e-3 * R_GAS))


# --------------------------------------------------------------------------- timing

#: the fastest warm run of every figure [s], by label: on a shared machine the median
#: carries the waits for a core, the fastest run less so
BEST: dict[str, float] = {}


def timed(func: Callable[[], Any], repeat: int, label: str) -> tuple[float, float, Any]:
    """First call and the median of ``repeat`` further calls [s], and the last result."""
    start = time.perf_counter()
    out = func()
    first = time.perf_counter() - start
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - start)
    BEST[label] = min(times)
    return first, statistics.median(times), out


def sweep_wall(runs: int) -> float:
    """Wall time [s] of ``pneumo sweep`` over ``runs`` closed-loop designs, 2 workers, in a
    fresh process (imports and the compiled kernel's load included)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "pneumo", "sweep", str(BANG_BANG), "--vary",
               f"load.mass=5:40:{runs}", "--workers", "2", "-q", "-o",
               str(Path(tmp) / "sweep.csv")]
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
        start = time.perf_counter()
        subprocess.run(cmd, check=True, env=env, cwd=tmp)
        return time.perf_counter() - start


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15, help="warm runs per figure")
    parser.add_argument("--runs", type=int, default=400, help="designs of the sweep")
    args = parser.parse_args()
    rep = args.repeat
    print(f"load average before: {load_average()}")

    # the anchors, checked against pneumo's S1 before they are timed
    s1 = pneumo.load("S1")
    first_s1, warm_s1, result = timed(s1.run, rep * 4, "s1")
    m = result.metrics()
    first_sp, warm_sp, (_, y, events) = timed(s1_scipy, rep, "scipy")
    TA, TB = anchor_figures(y[:, -1])
    print(f"S1 by pneumo: t_move {m['t_move'] * 1e3:.3f} ms, stroke end "
          f"{m['t_stroke_end']:.5f} s, TA {m['TA_final']:.2f} K, TB {m['TB_final']:.2f} K")
    print(f"S1 by scipy:  t_move {events[0] * 1e3:.3f} ms, stroke end {events[1]:.5f} s, "
          f"TA {TA:.2f} K, TB {TB:.2f} K")
    compiled = s1_compiled(events)
    if compiled is not None:
        first_cl, warm_cl, y_end = timed(compiled, rep * 20, "limit")
        TA, TB = anchor_figures(y_end)
        print(f"S1 compiled:  the same events, TA {TA:.2f} K, TB {TB:.2f} K")

    paper = pneumo.load_preset("paper")
    first_p, warm_p, rp = timed(paper.run, rep, "paper")
    long_lines = pneumo.load(ROOT / "examples" / "seed" / "paper_long_lines.toml")
    first_l, warm_l, _ = timed(long_lines.run, max(3, rep // 3), "long")
    loop = pneumo.load(BANG_BANG, ['control.scan="1 ms"'])
    first_c, warm_c, _ = timed(lambda: loop.run(loop="compiled"), rep, "loop")
    first_sw = sweep_wall(args.runs)
    warm_sw = sweep_wall(args.runs)

    acc, rej, ev = rp.info["accepted"], rp.info["rejected"], rp.info["rhs_evaluations"]
    has_limit = compiled is not None

    def best(label: str) -> str:
        return ms(BEST[label]) if label in BEST else "-"

    def ratio(label: str, anchor: str, warm: float, warm_anchor: float) -> str:
        if anchor not in BEST:
            return "(no numbalsoda)"
        return f"{warm / warm_anchor:.3g}x ({BEST[label] / BEST[anchor]:.3g}x)"

    sweep_ratio = f"{warm_sw / warm_sp:.0f}x ({warm_sw / BEST['scipy']:.0f}x)"
    rows = [
        "| run | first run | warm median | fastest warm | ratio: median (fastest) | target |",
        "|---|---|---|---|---|---|",
        f"| S1 (1 s) | {ms(first_s1)} | {ms(warm_s1)} | {best('s1')} | "
        f"{ratio('s1', 'limit', warm_s1, warm_cl if has_limit else 1.0)} the compiled limit "
        "| <= 2x |",
        f"| paper (2 s): {acc} accepted, {rej} rejected ({rej / (acc + rej):.1%}), "
        f"{ev / (acc + rej):.1f} evaluations per attempted step | {ms(first_p)} | "
        f"{ms(warm_p)} | {best('paper')} | {ratio('paper', 'scipy', warm_p, warm_sp)} "
        "plain scipy S1 | <= 0.3x, <= 15 % rejected, <= 10 evaluations |",
        f"| paper_long_lines (2 s) | {ms(first_l)} | {ms(warm_l)} | {best('long')} | "
        f"{ratio('long', 'scipy', warm_l, warm_sp)} plain scipy S1 | <= 1.0x |",
        f"| position_bang_bang closed loop (2 s at 1 ms) | {ms(first_c)} | {ms(warm_c)} | "
        f"{best('loop')} | {ratio('loop', 'scipy', warm_c, warm_sp)} plain scipy S1 "
        "| <= 0.2x |",
        f"| {args.runs} closed-loop 2 s runs, `sweep --workers 2` (a fresh process each; "
        f"first and second sweep) | {first_sw:.2f} s | {warm_sw:.2f} s "
        f"({args.runs / warm_sw:.0f} runs/s) | | {sweep_ratio} plain scipy S1 | <= 40x |",
        f"| anchor: plain scipy LSODA script of S1 (rtol 1e-6, events) | {ms(first_sp)} | "
        f"{ms(warm_sp)} | {best('scipy')} | 1 | |",
    ]
    if has_limit:
        rows.append(f"| anchor: compiled limit, S1 as a numba cfunc in numbalsoda's LSODA "
                    f"(event times given) | {ms(first_cl)} (compiles) | {ms(warm_cl)} | "
                    f"{best('limit')} | {ratio('limit', 'scipy', warm_cl, warm_sp)} plain "
                    "scipy S1 | |")
    else:
        rows.append("| anchor: compiled limit | numbalsoda is not installed "
                    "(apt-get install gfortran; pip install numbalsoda) | | | | |")
    print("\n".join(rows))
    print(f"load average after: {load_average()}")


if __name__ == "__main__":
    main()
