"""Issue 17's servo-pneumatic position targets: run the grid, print the table.

``position_servo`` (``examples/control/position_servo.toml``: the seed's 80/36 x 400 mm
cylinder, a 5/3 proportional valve of C 5.5 dm^3/(s bar)) on steps of 1, 10, 100 and
300 mm with 5 and 25 kg, each from three starts:

* ``mid-stroke``: at rest at 50 mm, the chamber pressures in balance (steps outwards);
* ``retracted end``: at the end stop x = 0, chamber A at ambient and B at the supply
  (as a retraction leaves them), steps outwards;
* ``extended end``: at x = 400 mm, A at the supply and B at ambient, steps inwards;

and the 200 mm step from each start for the settling time to +-0.1 mm, every run with
two realisations of the sensors' noise (seeds 1 and 2, ``--seeds``).  Targets:
steady-state error <= 0.05 mm (the error at the end of the 1.2 s run), overshoot <=
0.5 mm, 200 mm settled to +-0.1 mm within 0.5 s.  Every run keeps the example's
non-idealities (1 ms analogue output delay, 1 ms scan, 0.01 mm resolution with
noise, 12-bit pressure sensors with noise).

Prints a markdown table (target, conditions, measured worst, bound, met) and every
run's figures, the time per closed-loop run (first and median of the warm runs), and
writes ``docs/img/servo_position.png`` (position over time of the 200 mm steps).

Usage::

    PYTHONPATH=src python benchmarks/bench_servo.py [--no-plots] [--set KEY=VALUE ...]

About a minute on one core.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402

EXAMPLE = ROOT / "examples" / "control" / "position_servo.toml"
IMG = ROOT / "docs" / "img"

STEPS_MM = (1.0, 10.0, 100.0, 300.0)
MASSES_KG = (5.0, 25.0)
SETTLE_STEP_MM = 200.0
T_END = 1.2
BOUNDS = {"sse_mm": 0.05, "overshoot_mm": 0.5, "settle_s": 0.5}
#: the settling band of the servo target [m]
BAND = 0.1e-3


def start_overrides(start: str, supply_bar: float = 7.0, ambient_bar: float = 1.0
                    ) -> tuple[float, list[str]]:
    """The start position [mm] and the overrides that put the piston there at rest."""
    if start == "mid-stroke":
        return 50.0, []  # the example's own balanced start
    if start == "retracted end":
        return 0.0, ['components.cylinder.x0="0 mm"',
                     f'components.cylinder.pA0="{ambient_bar:g} bar abs"',
                     f'components.cylinder.pB0="{supply_bar:g} bar abs"']
    return 400.0, ['components.cylinder.x0="400 mm"',
                   f'components.cylinder.pA0="{supply_bar:g} bar abs"',
                   f'components.cylinder.pB0="{ambient_bar:g} bar abs"']


STARTS = ("mid-stroke", "retracted end", "extended end")


def run_step(start: str, step_mm: float, mass: float, seed: int, extra: list[str]
             ) -> dict[str, Any]:
    """One step with the sensors' noise of ``seed``: its figures and the run's wall time [s]."""
    x0, overrides = start_overrides(start)
    target = x0 - step_mm if start == "extended end" else x0 + step_mm
    overrides = [*overrides, f'control.setpoint=[{{t=0, value="{target:g} mm"}}]',
                 f'components.load.mass="{mass:g} kg"', f'simulation.t_end="{T_END:g} s"',
                 f"control.seed={seed}", *extra]
    sim = pneumo.load(EXAMPLE, overrides)
    began = time.perf_counter()
    result = sim.run()
    wall = time.perf_counter() - began
    m = result.metrics()
    t, x = result.t, result.signals["cylinder.x"].values
    outside = np.nonzero(np.abs(x - target * 1e-3) > BAND)[0]
    settle = 0.0 if outside.size == 0 else (
        float(t[outside[-1] + 1]) if outside[-1] + 1 < t.size else None)
    return {"start": start, "step": step_mm, "mass": mass, "seed": seed, "sse_mm": m["sse_mm"],
            "overshoot_mm": m["overshoot_mm"], "settle_s": settle, "wall": wall,
            "t": t, "x": x, "target": target}


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def table(runs: list[dict[str, Any]]) -> list[str]:
    """The markdown rows: each target's worst case per start, with where it is."""
    seeds = "/".join(str(s) for s in sorted({r["seed"] for r in runs}))
    lines = ["| target | start | conditions | measured (worst) | bound | met |",
             "|---|---|---|---|---|---|"]
    for start in STARTS:
        grid = [r for r in runs if r["start"] == start and r["step"] != SETTLE_STEP_MM]
        for key, label in (("sse_mm", "steady-state error [mm]"),
                           ("overshoot_mm", "overshoot [mm]")):
            worst = max(grid, key=lambda r: r[key])
            met = worst[key] <= BOUNDS[key]
            lines.append(f"| {label} | {start} | steps 1/10/100/300 mm x 5/25 kg x noise "
                         f"seeds {seeds} (worst: {worst['step']:g} mm, {worst['mass']:g} kg, "
                         f"seed {worst['seed']}) | "
                         f"{_fmt(worst[key])} | <= {BOUNDS[key]:g} | "
                         f"{'met' if met else 'missed'} |")
        for mass in MASSES_KG:
            settles = [r["settle_s"] for r in runs if r["start"] == start
                       and r["step"] == SETTLE_STEP_MM and r["mass"] == mass]
            slowest = None if None in settles else max(settles)
            met = slowest is not None and slowest <= BOUNDS["settle_s"]
            lines.append(f"| settled to +-0.1 mm [s] | {start} | 200 mm step, {mass:g} kg, "
                         f"seeds {seeds} | {_fmt(slowest)} | <= {BOUNDS['settle_s']:g} | "
                         f"{'met' if met else 'missed'} |")
    return lines


def plot(runs: list[dict[str, Any]], path: Path) -> None:
    """Position over time of the 200 mm steps, one panel per start."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=False)
    for ax, start in zip(axes, STARTS, strict=True):
        first = min(r["seed"] for r in runs)
        for r in (r for r in runs if r["start"] == start and r["step"] == SETTLE_STEP_MM
                  and r["seed"] == first):
            ax.plot(r["t"], r["x"] * 1e3, label=f"{r['mass']:g} kg")
        ax.set_title(f"200 mm step from the {start}" if start != "mid-stroke"
                     else "200 mm step from mid-stroke")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("x [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-plots", action="store_true", help="write no figure")
    parser.add_argument("--seeds", default="1,2", help="noise seeds every condition is "
                        "run with (default 1,2)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="an override for every run (e.g. control.gains.kx=20)")
    args = parser.parse_args(argv)
    runs = []
    for seed in (int(s) for s in args.seeds.split(",")):
        for start in STARTS:
            for step in (*STEPS_MM, SETTLE_STEP_MM):
                for mass in MASSES_KG:
                    runs.append(run_step(start, step, mass, seed, args.set))
    print("\n".join(table(runs)))
    print("\n| start | step [mm] | mass [kg] | seed | sse [mm] | overshoot [mm] | "
          "settled +-0.1 mm [s] |")
    print("|---|---|---|---|---|---|---|")
    for r in runs:
        print(f"| {r['start']} | {r['step']:g} | {r['mass']:g} | {r['seed']} | "
              f"{_fmt(r['sse_mm'])} | "
              f"{_fmt(r['overshoot_mm'])} | {_fmt(r['settle_s'])} |")
    walls = [r["wall"] for r in runs]
    print(f"\nclosed-loop run of {T_END:g} s (compiled loop): first {walls[0] * 1e3:.1f} ms, "
          f"median of the other {len(walls) - 1} {statistics.median(walls[1:]) * 1e3:.1f} ms")
    if not args.no_plots:
        plot(runs, IMG / "servo_position.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
