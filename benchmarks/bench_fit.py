"""Benchmark of ``pneumo fit``: four parameters from two 1 s logs at 1 kHz.

The logs are made as the tests make them: S1 with a known truth (Coulomb friction
120 N, valve C 2.5 dm^3/(s bar), viscous friction 60 N s/m, a wall heat conductance
of 0.5 W/K in both chambers at ``thermal = "wall"``), 0.05 mm and 0.01 bar of white
noise, in lab units (ms, mm, bar gauge); one log with 5 kg, one with 20 kg, 300 N and a
5 bar abs supply.  The fit starts from the base file's values and is timed from the
command line's call to its answer, first run (the solver compiled, no cache of the
logs) and then warm, median of the repeats.  Target (issue "From bench logs to a
calibrated model"): <= 120 s on this machine.

    python benchmarks/bench_fit.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import pneumo
from pneumo.studies.fit import ExperimentSpec, fit

TRUTH = {"components.load.coulomb": 120.0, "components.valve.flow.C": 2.5e-8,
         "components.load.viscous": 60.0, "components.cylinder.heat_conductance": 0.5}
SETS = ["components.load.coulomb=120 N", "components.load.static=120 N",
        "components.valve.flow.C=2.5 dm^3/(s bar)", "components.load.viscous=60 N s/m",
        "components.cylinder.heat_conductance=0.5 W/K"]
BASE = ["components.cylinder.thermal=wall", "components.cylinder.heat_conductance=1 W/K",
        "components.load.viscous=20 N s/m"]
EXPERIMENTS = [["components.load.mass=5 kg"],
               ["components.load.mass=20 kg", "components.load.force=300 N",
                "components.supply.p=5 bar abs", "components.cylinder.pB0=5 bar abs"]]
MAPS = ["time_ms=t [ms]", "position_mm=cylinder.x [mm]", "pA_bar_g=cylinder.A.p [bar gauge]",
        "pB_bar_g=cylinder.B.p [bar gauge]"]
VARY = ["components.load.coulomb=10:200 N", "components.valve.flow.C=1:8 dm^3/(s bar)",
        "components.load.viscous=0:200 N s/m",
        "components.cylinder.heat_conductance=0.05:5 W/K"]


def make_log(path: Path, sets: list[str], seed: int) -> None:
    r = pneumo.load("S1", [*BASE, *SETS, *sets, "simulation.rtol=1e-10"]).run()
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    rng = np.random.default_rng(seed)
    cols = [t * 1e3, np.interp(t, r.t, r["cylinder.x"]) * 1e3 + rng.normal(0, 0.05, t.size)]
    for name in ("cylinder.A.p", "cylinder.B.p"):
        cols.append((np.interp(t, r.t, r[name]) - 1e5) / 1e5 + rng.normal(0, 0.01, t.size))
    rows = ["time_ms,position_mm,pA_bar_g,pB_bar_g"]
    rows += [",".join(f"{v:.7g}" for v in row) for row in zip(*cols, strict=True)]
    path.write_text("\n".join(rows) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-fit-"))
    specs = []
    for k, sets in enumerate(EXPERIMENTS):
        path = folder / f"log_{k}.csv"
        make_log(path, sets, k + 1)
        specs.append(ExperimentSpec(str(path), sets))
    times = []
    for i in range(1 + args.repeat):
        started = time.perf_counter()
        f = fit("S1", specs, VARY, common_sets=BASE, common_maps=MAPS)
        times.append(time.perf_counter() - started)
        if i == 0:
            print(f"first run: {times[0]:.1f} s, {f.evaluations} evaluations, "
                  f"{'converged' if f.converged else 'not converged'}")
            for key, truth in TRUTH.items():
                low, high = f.ci95[key]
                inside = low is not None and high is not None and low <= truth <= high
                print(f"  {key}: {f.values[key]:.5g} (truth {truth:.5g}; 95 %: "
                      f"{low:.5g} to {high:.5g}: {'inside' if inside else 'OUTSIDE'})")
            for w in f.warnings:
                print(f"  warning: {w}")
    warm = times[1:]
    print(f"warm: median {statistics.median(warm):.1f} s over {len(warm)} runs "
          f"(min {min(warm):.1f}, max {max(warm):.1f}); target <= 120 s")


if __name__ == "__main__":
    main()
