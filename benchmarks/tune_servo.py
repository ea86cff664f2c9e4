"""How ``position_servo``'s default gains were found: differential evolution on the worst
case of the servo targets over the benchmark's grid.

The grid is ``bench_servo``'s: steps of 1, 10, 100, 300 and 200 mm from mid-stroke and
from both end stops, with 5 and 25 kg, each with two realisations of the sensors'
noise (seeds 1, 2 and 3: a set tuned on one realisation alone met the targets there
and missed them by up to six times on another), 90 runs of 1.2 s.  A set of gains scores the
worst over the grid of

    J = max(sse / 0.05 mm, overshoot / 0.5 mm, t_settle(200 mm) / 0.5 s)

(< 1: every target met, with that margin); a run that does not settle to +-0.1 mm
scores ``(1.2 s + sse) / 0.5 s``.  The gains vary on a log scale within the bounds
below; scipy's ``differential_evolution`` (seeded, deterministic) starts from a
seeded random population that includes the previous defaults.  Each condition's
scenario is loaded once and its gains set in place, so a set costs 90 compiled
closed-loop runs (about 3 s); a set already run (as rounded) is not run again, and a
set already worse than ``J = 2`` on the conditions run so far is not run further.

Usage::

    PYTHONPATH=src python benchmarks/tune_servo.py [--generations 25] [--seed 2] [--compass 0.2]

then a compass search from the best set (each gain up and down by ``--compass``, 20 %
at first, halved whenever no gain improves the worst case, down to 2 %); prints the
best set after every generation and improvement and, at the end, the gains as they go
into ``src/pneumo/control/servo.py`` and every condition's figures.  About 20 to 40
minutes on two cores.  ``pneumo tune`` does the same for independent conditions
(``--over``); the starts here couple the position with both chamber pressures, which
its grid cannot express.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_servo import (  # noqa: E402
    BAND,
    BOUNDS,
    EXAMPLE,
    MASSES_KG,
    SETTLE_STEP_MM,
    STARTS,
    STEPS_MM,
    T_END,
    start_overrides,
)

import pneumo  # noqa: E402
from pneumo.errors import SolverError  # noqa: E402

#: the gains tuned and their bounds (SI)
BOUNDS_SI = {
    "kx": (10.0, 40.0), "a_brake": (5.0, 20.0), "kv": (600.0, 2500.0), "ki": (3e4, 3e6),
    "r_break": (10.0, 3000.0), "f_scale": (100.0, 500.0), "f_fric": (20.0, 70.0),
    "e_fric": (2e-5, 1e-3), "u_overlap": (0.01, 0.08), "u_band": (1e-3, 0.05),
    "tol": (1e-5, 4.5e-5),
}
#: the sensors' noise realisations every condition is run with
SEEDS = (1, 2, 3)
#: stop running a set's conditions once it is this bad
HOPELESS = 2.0


def conditions() -> list[tuple[tuple[str, float, float, int], Any, float]]:
    """Every condition of the grid: its key, its loaded scenario and its target [m]."""
    out = []
    for seed in SEEDS:
        for start in STARTS:
            for step in (*STEPS_MM, SETTLE_STEP_MM):
                for mass in MASSES_KG:
                    x0, overrides = start_overrides(start)
                    target = x0 - step if start == "extended end" else x0 + step
                    sim = pneumo.load(EXAMPLE, [
                        *overrides, f'control.setpoint=[{{t=0, value="{target:g} mm"}}]',
                        f'components.load.mass="{mass:g} kg"',
                        f'simulation.t_end="{T_END:g} s"', f"control.seed={seed}"])
                    out.append(((start, step, mass, seed), sim, target * 1e-3))
    return out


def score(sim: Any, target: float, step: float) -> tuple[float, float, float, float]:
    """J of one run, with its sse [mm], overshoot [mm] and settling time [s]."""
    result = sim.run()
    m = result.metrics()
    t, x = result.t, result["cylinder.x"]
    outside = np.nonzero(np.abs(x - target) > BAND)[0]
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] + 1 < t.size:
        settle = float(t[outside[-1] + 1])
    else:
        settle = T_END + min(1.0, m["sse_mm"])
    j = max(m["sse_mm"] / BOUNDS["sse_mm"], m["overshoot_mm"] / BOUNDS["overshoot_mm"],
            settle / BOUNDS["settle_s"] if step == SETTLE_STEP_MM else 0.0)
    return j, m["sse_mm"], m["overshoot_mm"], settle


def main(argv: list[str] | None = None) -> int:
    from scipy.optimize import differential_evolution

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=25)
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--compass", type=float, default=0.2,
                        help="first step of the compass search after it (0: none)")
    args = parser.parse_args(argv)
    grid = conditions()
    spec = grid[0][1].control.spec
    names = list(BOUNDS_SI)
    index = [spec.params.index(n) for n in names]
    lo = np.log([BOUNDS_SI[n][0] for n in names])
    hi = np.log([BOUNDS_SI[n][1] for n in names])
    defaults = np.log([float(grid[0][1].control.params[k]) for k in index])

    #: J of every set of gains run (as rounded): a set met again is not run again
    known: dict[tuple[float, ...], float] = {}

    def worst(z: np.ndarray, verbose: bool = False) -> float:
        # four significant digits, so that the gains written are the gains that ran: the
        # stick-slip at the target makes a run sensitive to the fifth
        values = np.array([float(f"{v:.4g}") for v in np.exp(z)])
        if not verbose and tuple(values) in known:
            return known[tuple(values)]
        j_max = 0.0
        for key, sim, target in grid:
            sim.control.params[index] = values
            try:
                j, sse, overshoot, settle = score(sim, target, key[1])
            except SolverError:
                known[tuple(values)] = 1e3
                return 1e3
            if verbose:
                print(f"  {key[0]:>13} {key[1]:5g} mm {key[2]:3g} kg seed {key[3]}: "
                      f"sse {sse:.3f} mm, "
                      f"overshoot {overshoot:.3f} mm, settled {settle:.3f} s, J {j:.2f}")
            j_max = max(j_max, j)
            if j_max > HOPELESS and not verbose:
                break
        known[tuple(values)] = j_max
        return j_max

    rng = np.random.default_rng(args.seed)
    population = np.clip(np.array([defaults, *(lo + rng.random(len(names)) * (hi - lo)
                                               for _ in range(6 * len(names) - 1))]), lo, hi)
    began = time.perf_counter()

    def report(z: np.ndarray, convergence: float = 0.0) -> None:
        shown = ", ".join(f"{n} {v:.4g}" for n, v in zip(names, np.exp(z), strict=True))
        print(f"{time.perf_counter() - began:6.0f} s  J {worst(z):.3f}  {shown}", flush=True)

    if args.generations > 0:
        result = differential_evolution(worst, list(zip(lo, hi, strict=True)),
                                        seed=args.seed, maxiter=args.generations, tol=1e-4,
                                        polish=False, init=population, callback=report)
        z, j, sets = result.x, float(result.fun), int(result.nfev)
    else:
        z, sets = defaults.copy(), 1
        j = worst(z)
    # then a compass search from the best: each gain up and down by a factor, kept when
    # the worst case improves, the factor halved when no gain improves it
    factor = args.compass
    while factor >= 0.02:
        improved = False
        for k in range(len(names)):
            for sign in (1.0, -1.0):
                trial = z.copy()
                trial[k] = min(hi[k], max(lo[k], trial[k] + sign * np.log1p(factor)))
                j_trial = worst(trial)
                sets += 1
                if j_trial < j:
                    z, j, improved = trial, j_trial, True
                    report(z)
                    break
        if not improved:
            factor /= 2.0
    best = np.exp(z)
    print(f"\nbest J {j:.3f} after {sets} sets ({time.perf_counter() - began:.0f} s):")
    for n, v in zip(names, best, strict=True):
        print(f'    "{n}": {float(f"{v:.4g}")!r},')
    worst(np.log(best), verbose=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
