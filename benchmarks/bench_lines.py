"""Distributed pipes: what they cost and what they change.

* cost: the paper scenario with its four pipes lumped and distributed (default
  segmentation), median of repeated warm runs, the first run (which may compile the
  kernel) separately;
* the seed's exhaust-path statement: chamber B's peak pressure against the length of
  the pipe from the valve to chamber B (0.5 to 5 m), lumped and distributed;
* the paper scenario with 5 m lines from the valve to each chamber;
* the position PID example with 5 m lines from the valve to each chamber;
* the lumped pipe's steady laws, compiled and warm: nanoseconds per evaluation of
  ``isothermal_pipe_flow`` (and of the Fanno law) on the pressures the paper scenario's
  four pipes see, and on sets of arguments in each regime (laminar, blend, turbulent,
  choked).

Usage::

    PYTHONPATH=src python benchmarks/bench_lines.py [--repeats 5] [--only law]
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


def paper_pipe_arguments() -> np.ndarray:
    """(p_up, p_down, T_up, d, L, roughness) of every lumped pipe of the paper scenario at
    every recorded instant where its ends' pressures differ."""
    from pneumo.circuit import network as nw
    from pneumo.physics.flow import LAW_PIPE

    sim = pneumo.load_preset("paper")
    net, r = sim.network, sim.run()
    rows = []
    for e in range(net.edge_i.shape[0]):
        if net.edge_i[e, nw.EI_LAW] != LAW_PIPE:
            continue
        length, diameter, roughness = net.pipe_f[net.edge_i[e, nw.EI_BLOCK], :3]
        a, b = (net.node_names[net.edge_i[e, k]] for k in (nw.EI_A, nw.EI_B))
        for pa, Ta, pb, Tb in zip(r[f"{a}.p"], r[f"{a}.T"], r[f"{b}.p"], r[f"{b}.T"],
                                  strict=True):
            if pa != pb:
                up = (pa, Ta, pb) if pa > pb else (pb, Tb, pa)
                rows.append((up[0], up[2], up[1], diameter, length, roughness))
    return np.array(rows)


def regime_arguments(rng: np.random.Generator, n: int = 2000) -> dict[str, np.ndarray]:
    """Arguments drawn in each regime of the isothermal law (1 to 10 bar abs inlets,
    2 to 20 mm bores, 0.1 to 10 m, smooth and drawn tubing)."""
    from pneumo.physics.lines import air_viscosity
    from pneumo.physics.pipeflow import RE_LAMINAR, RE_TURBULENT, isothermal_pipe_flow

    sets: dict[str, list[tuple[float, ...]]] = {k: [] for k in (
        "laminar", "blend", "turbulent", "choked")}
    while min(len(v) for v in sets.values()) < n:
        p1 = 10 ** rng.uniform(5.0, 6.0)
        p2 = p1 * (1.0 - 10 ** rng.uniform(-6.0, -0.05))
        d, L = 10 ** rng.uniform(-2.7, -1.7), 10 ** rng.uniform(-1.0, 1.0)
        eps = rng.choice([0.0, 1.5e-6])
        q = isothermal_pipe_flow(p1, p2, 293.15, d, L, eps, air_viscosity(293.15), 287.05)
        Re = 4.0 * q / (np.pi * d * air_viscosity(293.15))
        # choked: the outlet moves at the isothermal sound speed, G sqrt(R T) = p_out
        choked = q / (0.25 * np.pi * d * d) * np.sqrt(287.05 * 293.15) > p2 * (1.0 - 1e-9)
        key = ("choked" if choked else "laminar" if Re <= RE_LAMINAR
               else "blend" if Re < RE_TURBULENT else "turbulent")
        if len(sets[key]) < n:
            sets[key].append((p1, p2, 293.15, d, L, eps))
    return {k: np.array(v) for k, v in sets.items()}


def law_cost(repeats: int) -> None:
    import numba

    from pneumo._jit import compile_graph
    from pneumo.physics.fanno import fanno_pipe_flow
    from pneumo.physics.lines import air_viscosity
    from pneumo.physics.pipeflow import isothermal_pipe_flow

    # the columns: p_up, p_down, T_up, d, L, roughness and the viscosity at T_up
    iso = compile_graph(isothermal_pipe_flow, entry=False)
    fanno = compile_graph(fanno_pipe_flow, entry=False)

    @numba.njit
    def iso_loop(args: np.ndarray) -> float:  # pragma: no cover - compiled
        total = 0.0
        for i in range(args.shape[0]):
            total += iso(args[i, 0], args[i, 1], args[i, 2], args[i, 3], args[i, 4],
                         args[i, 5], args[i, 6], 287.05)
        return total

    @numba.njit
    def fanno_loop(args: np.ndarray) -> float:  # pragma: no cover - compiled
        total = 0.0
        for i in range(args.shape[0]):
            total += fanno(args[i, 0], args[i, 1], args[i, 2], args[i, 3], args[i, 4],
                           args[i, 5], args[i, 6], 1.4, 287.05)
        return total

    def per_call(loop: object, args: np.ndarray) -> float:
        loop(args[:2])  # type: ignore[operator]
        times = []
        for _ in range(max(11, repeats)):
            t0 = time.perf_counter()
            loop(args)  # type: ignore[operator]
            times.append(time.perf_counter() - t0)
        # the best of the loops: on a shared machine the others wait for a core
        return 1e9 * min(times) / args.shape[0]

    sets = {"paper's four pipes": paper_pipe_arguments()}
    sets.update(regime_arguments(np.random.default_rng(1)))
    print("lumped pipe law, compiled, warm: ns per evaluation, best of repeated loops")
    print(f"  {'arguments':20s} {'n':>6s} {'isothermal':>11s} {'adiabatic':>10s}")
    for label, args in sets.items():
        args = np.column_stack([args, [air_viscosity(T) for T in args[:, 2]]])
        print(f"  {label:20s} {args.shape[0]:6d} {per_call(iso_loop, args):11.0f} "
              f"{per_call(fanno_loop, args):10.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only", choices=("cost", "exhaust", "long", "control", "law"))
    args = parser.parse_args()
    if args.only in (None, "cost"):
        cost(args.repeats)
    if args.only in (None, "exhaust"):
        exhaust_path()
    if args.only in (None, "long"):
        long_lines()
    if args.only in (None, "control"):
        control()
    if args.only in (None, "law"):
        law_cost(args.repeats)


if __name__ == "__main__":
    main()
