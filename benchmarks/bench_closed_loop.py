"""Issue 12's speed targets: the closed loop compiled whole, against the Python loop,
and the open loop of the reference scenarios S1 to S9.

For every run it prints the first run in this process (which loads or compiles the
kernel and the controller) and the median of warm repeated runs.  The closed-loop
rows also give the compiled call alone (sensors, controller, actuators, plant and
derived signals, no recording).

Usage::

    PYTHONPATH=src python benchmarks/bench_closed_loop.py [--repeat 15] [--only closed|open]

Targets (warm median, this machine): position_bang_bang 2 s at a 1 ms scan <= 10 ms,
at 0.5 ms <= 20 ms; S1 to S9 <= 0.6 ms a run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402
from pneumo.control import compiled as compiled_loop  # noqa: E402
from pneumo.solvers.fast import kernel_kind  # noqa: E402

EXAMPLE = ROOT / "examples" / "control" / "position_bang_bang.toml"


def timed(func: Callable[[], object], repeat: int) -> tuple[float, float]:
    """First call and the median of ``repeat`` further calls [s]."""
    start = time.perf_counter()
    func()
    first = time.perf_counter() - start
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return first, statistics.median(times)


def loop_only(sim: pneumo.Simulation, repeat: int) -> float:
    """Median time of the compiled loop's call alone [s] (no recording)."""
    control = sim.control
    assert control is not None
    settings = sim.scenario.simulation
    max_step = sim.check()
    times = []
    for _ in range(repeat + 1):
        start = time.perf_counter()
        compiled_loop.run_compiled(control, settings.rtol, max_step, settings.max_steps)
        times.append(time.perf_counter() - start)
    return statistics.median(times[1:])


def closed_rows(repeat: int) -> list[str]:
    rows = ["| run | loop | first run | warm median | compiled call alone | target |",
            "|---|---|---|---|---|---|"]
    for scan, target in (("1 ms", 10e-3), ("0.5 ms", 20e-3)):
        sim = pneumo.load(EXAMPLE, [f'control.scan="{scan}"'])
        for loop in ("compiled", "python"):
            first, warm = timed(lambda sim=sim, loop=loop: sim.run(loop=loop),
                                repeat if loop == "compiled" else max(3, repeat // 5))
            alone = f"{loop_only(sim, repeat) * 1e3:.2f} ms" if loop == "compiled" else "-"
            goal = f"<= {target * 1e3:g} ms" if loop == "compiled" else "(reference)"
            rows.append(f"| position_bang_bang 2 s, scan {scan} | {loop} | {first * 1e3:.1f} ms "
                        f"| {warm * 1e3:.2f} ms | {alone} | {goal} |")
    return rows


def integration_only(sim: pneumo.Simulation, repeat: int) -> float:
    """Median time of the compiled integration of an open-loop run alone [s]: no
    recording, no derived signals."""
    from pneumo.components.valves import Valve
    from pneumo.plant.reversal import run_with_reversals
    from pneumo.solvers import get_solver

    settings = sim.scenario.simulation
    max_step = sim.check()
    valves = {n: c for n, c in sim.scenario.components.items() if isinstance(c, Valve)}
    solver = get_solver("fast")

    def integrate() -> None:
        run_with_reversals(sim.network, sim.scenario.schedule, valves, solver, settings.rtol,
                           max_step, settings.max_steps)

    return timed(integrate, repeat)[1]


def open_rows(repeat: int) -> list[str]:
    rows = ["| scenario | first run | warm median | integration alone | run / integration "
            "| records | target |", "|---|---|---|---|---|---|---|"]
    for k in range(1, 10):
        sim = pneumo.load(f"S{k}")
        first, warm = timed(sim.run, repeat * 4)  # the first run before any other
        result = sim.run()
        alone = integration_only(sim, repeat * 4)
        rows.append(f"| S{k} | {first * 1e3:.2f} ms | {warm * 1e3:.3f} ms | "
                    f"{alone * 1e3:.3f} ms | {warm / alone:.2f} | {result.t.size} | <= 0.6 ms |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15, help="warm runs per figure")
    parser.add_argument("--only", choices=("closed", "open"), help="one table only")
    args = parser.parse_args()
    print(f"kernel: {kernel_kind()}")
    if args.only != "open":
        print("\n".join(closed_rows(args.repeat)))
    if args.only != "closed":
        print("\n".join(open_rows(args.repeat)))


if __name__ == "__main__":
    main()
