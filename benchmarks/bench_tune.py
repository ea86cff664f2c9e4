"""Issue 17 item 4: how fast ``pneumo tune`` runs the compiled closed loop, and one tuning.

1. One closed-loop run as tuning makes it (the gains and the condition set on the
   scenario, validated, the compiled loop run, the metrics computed): the first
   run in this process (it loads the compiled kernel and the controller) and the
   median of warm runs over the condition grid with changing gains, against
   ``sim.run()`` alone on the same scenario.
2. One realistic tuning: ``examples/control/position_bang_bang.toml``, four gains,
   the 3x3 grid of 5 to 40 kg and 5 to 8 bar abs, worst steady-state error with
   overshoot and settling targets (the command of
   ``examples/control/tuned/position_bang_bang_tuned.toml``).

Usage::

    PYTHONPATH=src python benchmarks/bench_tune.py [--repeat 30] [--budget 5000]
        [--workers N] [--skip-tuning] [--write TUNED.toml]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402
from pneumo.studies.executors import default_workers  # noqa: E402
from pneumo.studies.runner import Worker  # noqa: E402
from pneumo.studies.sweep import load_study  # noqa: E402

EXAMPLE = ROOT / "examples" / "control" / "position_bang_bang.toml"
VARY = ["control.gains.kx=5:60 1/s", "control.gains.a_brake=2:20 m/s^2",
        "control.gains.kv=300:5000 N s/m", "control.gains.t_lag=2:12 ms"]
OVER = ["load.mass=5:40 kg", "supply.p=5:8 bar abs"]
TARGETS = ["overshoot_mm<=1", "settling_s<=0.6 s"]


def conditions() -> list[dict[str, object]]:
    """The 3x3 grid of the tuning, with gains that change from run to run."""
    points = []
    for i, mass in enumerate(("5 kg", "22.5 kg", "40 kg")):
        for j, p in enumerate(("5 bar abs", "6.5 bar abs", "8 bar abs")):
            points.append({"components.load.mass": mass, "components.supply.p": p,
                           "control.gains.kv": f"{1000 + 200 * (3 * i + j)} N s/m"})
    return points


def run_rows(repeat: int) -> list[str]:
    worker = Worker(load_study(EXAMPLE))
    points = conditions()
    start = time.perf_counter()
    worker.metrics(points[0])
    first = time.perf_counter() - start
    times = []
    for k in range(repeat):
        start = time.perf_counter()
        worker.metrics(points[k % len(points)])
        times.append(time.perf_counter() - start)
    warm = statistics.median(times)
    sim = pneumo.load(EXAMPLE)
    sim.run()
    alone = []
    for _ in range(repeat):
        start = time.perf_counter()
        sim.run()
        alone.append(time.perf_counter() - start)
    bare = statistics.median(alone)
    return ["| run (position_bang_bang, 2 s, scan 1 ms) | first run | warm median | runs/s "
            "per process |", "|---|---|---|---|",
            f"| as tuning runs it (set, validate, compiled loop, metrics) | {first * 1e3:.0f} ms "
            f"| {warm * 1e3:.2f} ms | {1 / warm:.0f} |",
            f"| sim.run() alone | - | {bare * 1e3:.2f} ms | {1 / bare:.0f} |"]


def tuning_rows(budget: int, workers: int, write: str | None) -> list[str]:
    from pneumo.studies.tune import tune
    from pneumo.studies.tune_report import summary, write_scenario

    os.chdir(ROOT)  # the command in the tuned file names the example as from the checkout
    start = time.perf_counter()
    t = tune(str(EXAMPLE.relative_to(ROOT)), VARY, OVER, minimize="sse_mm", targets=TARGETS,
             grid_n=3, budget=budget, seed=0, workers=workers)
    total = time.perf_counter() - start
    before, _ = t.before.worst("sse_mm")
    after, where = t.after.worst("sse_mm")
    gains = ", ".join(f"{k.removeprefix('control.gains.')} = {v}" for k, v in t.values.items())
    if write:
        write_scenario(t, ROOT / write)
    return ["| tuning | runs | sets of gains | search | whole command | runs/s | worst sse_mm "
            "start -> tuned | targets |", "|---|---|---|---|---|---|---|---|",
            f"| position_bang_bang, 4 gains, 3x3 grid, {workers} workers | {t.runs} | "
            f"{t.evaluations} | {t.elapsed_s:.1f} s | {total:.1f} s | {t.runs_per_s:.0f} | "
            f"{before:.4f} -> {after:.4f} mm ({t.label(where)}) | "
            f"{'met' if t.feasible else 'missed'} |",
            "", f"tuned: {gains}", "", summary(t)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--budget", type=int, default=5000)
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--skip-tuning", action="store_true")
    parser.add_argument("--write", metavar="TUNED.toml",
                        help="write the tuned scenario (as 'pneumo tune -o' does)")
    args = parser.parse_args()
    print("\n".join(run_rows(args.repeat)))
    if not args.skip_tuning:
        print()
        print("\n".join(tuning_rows(args.budget, args.workers, args.write)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
