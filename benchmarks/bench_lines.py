"""Distributed pipes: what they cost and what they change.

* cost: the paper scenario with its four pipes lumped and distributed (default
  segmentation), median of repeated warm runs, the first run (which may compile the
  kernel) separately;
* the seed's exhaust-path statement: chamber B's peak pressure against the length of
  the pipe from the valve to chamber B (0.5 to 5 m), lumped and distributed;
* the paper scenario with 5 m lines from the valve to each chamber;
* the position PID example with 5 m lines from the valve to each chamber.

Usage::

    PYTHONPATH=src python benchmarks/bench_lines.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pneumo  # noqa: E402

PIPES = ("line_pipe", "supply_pipe", "pipe_A", "pipe_B")


def distributed(pipes: tuple[str, ...] = PIPES) -> list[str]:
    """Overrides that make the paper's pipes distributed."""
    return [f"components.{p}.model=distributed" for p in pipes]


def timed(sim: pneumo.Simulation, repeats: int) -> tuple[float, float, object]:
    """First run and the median of ``repeats`` warm runs [s], and the last result."""
    t0 = time.perf_counter()
    result = sim.run()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = sim.run()
        times.append(time.perf_counter() - t0)
    return first, statistics.median(times), result


def cost(repeats: int) -> None:
    lumped = timed(pneumo.load_preset("paper"), repeats)
    dist = timed(pneumo.load_preset("paper", distributed()), repeats)
    print("cost of the paper scenario (first run, warm median) [s]")
    print(f"  lumped pipes       {lumped[0]:7.3f} {lumped[1]:7.3f}")
    print(f"  distributed pipes  {dist[0]:7.3f} {dist[1]:7.3f}   ratio {dist[1] / lumped[1]:.2f}")


def peak_pb(overrides: list[str]) -> tuple[float, float]:
    """Chamber B's peak pressure during the extension stroke (before the return at 1 s)
    [Pa] and the time the stroke ends [s]."""
    r = pneumo.load_preset("paper", overrides).run()
    extending = r["t"] < 1.0
    return (float(np.max(r["cylinder.B.p"][extending])),
            float(r.metrics()["t_stroke_end"] or np.nan))


def exhaust_path() -> None:
    print("seed: chamber B's peak pressure while extending [bar abs] (stroke end [s]) "
          "against pipe_B's length")
    for diameter in ("10 mm", "4 mm"):
        for length in (0.5, 1.0, 2.0, 3.0, 5.0):
            key = [f"components.pipe_B.length='{length} m'",
                   f"components.pipe_B.diameter='{diameter}'"]
            lp, lt = peak_pb(key)
            dp, dt = peak_pb(key + distributed(("pipe_B",)))
            print(f"  {diameter} {length:3.1f} m  lumped {lp / 1e5:5.3f} ({lt:.3f})  "
                  f"distributed {dp / 1e5:5.3f} ({dt:.3f})")


def long_lines() -> None:
    five = ["components.pipe_A.length='5 m'", "components.pipe_B.length='5 m'"]
    print("paper, 5 m from the valve to each chamber: peak pB while extending [bar abs], "
          "stroke end [s]")
    for label, extra in (("1 m lumped", []), ("5 m lumped", five),
                         ("5 m distributed", five + distributed(("pipe_A", "pipe_B")))):
        p, t = peak_pb(extra)
        print(f"  {label:16s} {p / 1e5:5.3f}  {t:.3f}")


def pid_with_lines(model: str | None) -> tuple[float, float, float]:
    """Position PID example with 5 m pipes valve-cylinder: overshoot [mm] over 300 mm,
    time to within 1 mm of it [s] after the step at 1 s, and the error at the end [mm]."""
    text = (ROOT / "examples" / "control" / "position_pid.toml").read_text()
    if model is not None:
        text = text.replace('["valve.A", "cylinder.A"],', '["valve.A", "pipe_A.a"], '
                            '["pipe_A.b", "cylinder.A"],')
        text = text.replace('["valve.B", "cylinder.B"],', '["valve.B", "pipe_B.a"], '
                            '["pipe_B.b", "cylinder.B"],')
        pipes = "".join(f'\n[components.{p}]\ntype = "pipe"\ndiameter = "6 mm"\n'
                        f'length = "5 m"\nmodel = "{model}"\n' for p in ("pipe_A", "pipe_B"))
        text = text.replace("\n[circuit]", pipes + "\n[circuit]")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "pid.toml"
        path.write_text(text)
        r = pneumo.load(path).run()
    t, x = r["t"], r["cylinder.x"]
    late = t >= 1.0
    over = 1e3 * (np.max(x[late]) - 0.3)
    outside = late & (np.abs(x - 0.3) > 1e-3)
    settle = float(t[outside][-1] - 1.0) if outside.any() else 0.0
    return over, settle, 1e3 * abs(x[-1] - 0.3)


def control() -> None:
    print("position_pid, step 100 -> 300 mm at 1 s: overshoot [mm], time to 1 mm [s], "
          "final error [mm]")
    for label, model in (("no lines", None), ("5 m lumped", "lumped"),
                         ("5 m distributed", "distributed")):
        over, settle, err = pid_with_lines(model)
        print(f"  {label:16s} {over:6.2f} {settle:6.3f} {err:6.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only", choices=("cost", "exhaust", "long", "control"))
    args = parser.parse_args()
    if args.only in (None, "cost"):
        cost(args.repeats)
    if args.only in (None, "exhaust"):
        exhaust_path()
    if args.only in (None, "long"):
        long_lines()
    if args.only in (None, "control"):
        control()


if __name__ == "__main__":
    main()
