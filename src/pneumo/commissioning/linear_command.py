"""``pneumo linearize``: A, B, C, D of the plant at an instant or a held position, a Bode
and pole-zero plot."""

from __future__ import annotations

import argparse
import re
from typing import Any

import numpy as np

from pneumo.errors import InputError


def add_linear_command(sub: Any) -> None:
    """The ``linearize`` subcommand."""
    lin = sub.add_parser(
        "linearize", help="the plant's linear model (A, B, C, D) at an instant or a held "
        "position",
        description="Run the scenario's plant (following its schedule) to the given time "
        "(or hold its first piston at a position, both chambers shut in at pressures that "
        "balance the load: --at 'x=0.2 m') and print its linear model there: A, B, C, D "
        "with named states, inputs (path openings, load forces) and outputs, the poles "
        "and the natural frequencies.  A stuck piston is linearized as sliding.  --plot "
        "draws the Bode and pole-zero plot of one input to one output.")
    lin.add_argument("scenario", metavar="FILE", help="scenario file or built-in name")
    lin.add_argument("--at", default="t=0 s", metavar="'t=TIME' | 'x=POSITION'",
                     help="the operating point: the plant run to a time, e.g. 't=0.2 s' "
                     "(default 't=0 s'; with the scenario's controller running, if it has "
                     "one), or the first piston held at a position with both "
                     "chambers shut in at pressures that balance the load, e.g. 'x=0.2 m'")
    lin.add_argument("--plot", metavar="PATH",
                     help="write the Bode and pole-zero plot to a .png, .pdf or .svg file")
    lin.add_argument("--json", dest="json_path", metavar="PATH",
                     help="write states, inputs, outputs, A, B, C, D and the poles (and the "
                     "transfer function of --input to --output) as JSON; '-' for standard "
                     "output (the summary then goes to standard error)")
    lin.add_argument("--input", dest="input_name", metavar="NAME",
                     help="input of the transfer function and the plot (default: the first "
                     "load force)")
    lin.add_argument("--output", dest="output_name", metavar="NAME",
                     help="output of the transfer function and the plot (default: the "
                     "first piston position)")
    lin.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    lin.set_defaults(handler=_linearize)


def operating_point(text: str) -> tuple[str, float]:
    """``--at 't=0.2 s'`` as ("t", 0.2) [s], ``--at 'x=0.2 m'`` as ("x", 0.2) [m].

    >>> operating_point("t=0.2 s")
    ('t', 0.2)
    >>> operating_point("x = 150 mm")
    ('x', 0.15)
    """
    from pneumo.units import UnitError, parse_quantity

    allowed = "'t=TIME' or 'x=POSITION', such as 't=0.2 s' or 'x=0.2 m'"
    match = re.fullmatch(r"\s*([tx])\s*=\s*(.+)", text)
    if match is None:
        raise InputError("--at", text, allowed)
    key = match.group(1)
    try:
        value = parse_quantity(match.group(2), "time" if key == "t" else "length")
    except UnitError as exc:
        raise InputError("--at", text, f"{allowed} ({exc})") from None
    if value < 0:
        raise InputError("--at", text, f"a {'time' if key == 't' else 'position'} at or "
                         "after 0")
    return key, value


def held_plant(scenario: str, overrides: list[str], x: float) -> Any:
    """The scenario's plant with its first piston held at ``x`` [m] and both its chambers
    shut in, at pressures that balance the load.

    Chamber B keeps the scenario's initial pressure; chamber A takes the one that
    balances it, the ambient pressure on the rod and the load force
    (``pA A_cap = pB A_ann + p0 A_rod + F_load``: at rest friction carries nothing);
    both at their initial temperatures.  Every valve path is closed (openings 0, the
    inputs the model is taken about), whatever the valves' initial positions.
    """
    from pneumo.circuit import network as nw
    from pneumo.simulation import load

    sim = load(scenario, overrides)
    net = sim.network
    if not net.cyl_names:
        raise InputError("--at", f"x={x:g} m", "'t=TIME' for a scenario without a cylinder")
    cyl = str(net.cyl_names[0])
    f = net.cyl_f[0]
    stroke = float(f[nw.CF_STROKE])
    if not 0.0 < x < stroke:
        raise InputError("--at", f"x={x:g} m", f"a position inside {cyl}'s stroke, 0 to "
                         f"{stroke:g} m")
    p_b = sim.plant().read()[f"{cyl}.B.p"]
    p_a = (p_b * f[nw.CF_AANN] + f[nw.CF_P0] * f[nw.CF_AROD] + net.force[0]) / f[nw.CF_ACAP]
    held = load(scenario, [*overrides, f"components.{cyl}.x0={x!r}",
                           f"components.{cyl}.pA0={float(p_a)!r} Pa abs",
                           f"components.{cyl}.pB0={float(p_b)!r} Pa abs"])
    plant = held.plant(follow_schedule=False)
    plant.advance_to(0.0, {name: 0.0 for name in plant.inputs if name.endswith(".opening")})
    return plant


def _matrix(title: str, rows: list[str], cols: list[str], m: np.ndarray) -> list[str]:
    width = max(11, *(len(c) for c in cols))
    head = max(len(r) for r in rows)
    lines = [f"{title} ({len(rows)} x {len(cols)}):",
             " " * (head + 2) + "  ".join(f"{c:>{width}}" for c in cols)]
    for r, row in zip(rows, m, strict=True):
        lines.append(f"  {r:<{head}}" + "".join(f"  {v:>{width}.4g}" for v in row))
    return lines


def _polynomial(c: np.ndarray) -> str:
    """``c`` (highest power first) as ``a s^2 + b s + c``."""
    n = c.size - 1
    terms = [f"{v:.6g}" + (f" s^{n - k}" if n - k > 1 else " s" if n - k == 1 else "")
             for k, v in enumerate(c) if v != 0.0]
    return " + ".join(terms).replace("+ -", "- ") or "0"


def _complex(z: np.ndarray) -> str:
    return ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" if p.imag else f"{p.real:.4g}"
                     for p in z) or "none"


def _operating_plant(args: argparse.Namespace, key: str, value: float, sim: Any
                     ) -> tuple[Any, Any]:
    """The plant and the operating point of ``--at``: a time reached by the scenario's
    schedule or its closed loop, or a held position (``sim``: the scenario loaded)."""
    from pneumo.plant.linear import result_point
    from pneumo.simulation import load

    if key == "x":
        return held_plant(args.scenario, args.overrides, value), None
    if sim.control is None or value == 0.0:
        plant = sim.plant()
        plant.advance_to(value)
        return plant, None
    # the controller decides the valves: run its closed loop up to the instant
    result = load(args.scenario, [*args.overrides, f"simulation.t_end={value!r} s"]).run()
    plant = sim.plant(follow_schedule=False)
    return plant, result_point(plant, result)


def _linearize(args: argparse.Namespace) -> int:
    import json
    import sys

    from pneumo.commissioning.commands import require
    from pneumo.io.output import write_atomic
    from pneumo.io.paths import check_output, check_outputs
    from pneumo.plant.linear import linearize
    from pneumo.simulation import load

    key, value = operating_point(args.at)
    check_output("--plot", args.plot, ("png", "pdf", "svg"), stdout=False)
    check_output("--json", args.json_path, ("json",))
    check_outputs([("--json", args.json_path)])
    sim = load(args.scenario, args.overrides)
    name = sim.name
    plant, point = _operating_plant(args, key, value, sim)
    model = linearize(plant, point)
    for option, signal, pool in (("--input", args.input_name, model.inputs),
                                 ("--output", args.output_name, model.outputs)):
        if signal is not None and signal not in pool:
            raise InputError(option, signal, "one of " + ", ".join(pool))
    input_name = args.input_name or next(
        (n for n in model.inputs if n.endswith(".F_load")), model.inputs[0])
    output_name = args.output_name or next(
        (n for n in model.outputs if n.endswith(".x")), model.outputs[0])
    siso = (model.siso(output_name, input_name)
            if args.input_name or args.output_name or args.json_path else None)
    out = sys.stderr if args.json_path == "-" else sys.stdout
    where = (f"t = {model.t:g} s" + (" (closed loop)" if point is not None else "")
             if key == "t" else f"x = {value:g} m held, chambers shut in")
    lines = [f"linear model of {name} at {where}: {len(model.states)} states, "
             f"{len(model.inputs)} inputs, {len(model.outputs)} outputs (SI units)"]
    lines += _matrix("A", model.states, model.states, model.A)
    lines += _matrix("B", model.states, model.inputs, model.B)
    lines += _matrix("C", model.outputs, model.states, model.C)
    lines.append(f"D: zero ({len(model.outputs)} x {len(model.inputs)})"
                 if not model.D.any() else "D: see the API")
    lines.append("poles [1/s]: " + _complex(model.poles()))
    freqs = model.natural_frequencies()
    if freqs.size:
        lines.append("natural frequencies: " + ", ".join(
            f"{w:.5g} rad/s ({w / (2 * np.pi):.4g} Hz)" for w in freqs))
    if siso is not None and (args.input_name or args.output_name):
        lines += [f"transfer function {input_name} -> {output_name} (minimal, order "
                  f"{siso.order}):",
                  f"  numerator:   {_polynomial(siso.num)}",
                  f"  denominator: {_polynomial(siso.den)}",
                  f"  poles [1/s]: {_complex(siso.poles)}",
                  f"  zeros [1/s]: {_complex(siso.zeros)}",
                  f"  steady-state gain: {siso.dcgain:.6g}"
                  + (" (an integrator: no steady state)" if np.isinf(siso.dcgain) else "")]
    print("\n".join(lines), file=out)
    if args.json_path:
        text = json.dumps(_as_json(model, siso), indent=1) + "\n"
        if args.json_path == "-":
            sys.stdout.write(text)
        else:
            write_atomic(args.json_path, lambda f: f.write(text.encode()))
            print(f"wrote {args.json_path}", file=out)
    if args.plot:
        require("control", "linear")
        _plot(model, args.plot, input_name, output_name)
        print(f"wrote {args.plot}", file=out)
    return 0


def _as_json(model: Any, siso: Any) -> dict[str, Any]:
    """The model as plain lists (SI units); an infinite gain is null, never Infinity."""
    def pairs(z: np.ndarray) -> list[list[float]]:
        return [[float(p.real), float(p.imag)] for p in z]

    doc: dict[str, Any] = {
        "t": model.t, "states": model.states, "inputs": model.inputs,
        "outputs": model.outputs, "A": model.A.tolist(), "B": model.B.tolist(),
        "C": model.C.tolist(), "D": model.D.tolist(), "x0": model.x0.tolist(),
        "u0": model.u0.tolist(), "y0": model.y0.tolist(), "poles": pairs(model.poles())}
    if siso is not None:
        doc["transfer_function"] = {
            "input": siso.input, "output": siso.output, "num": siso.num.tolist(),
            "den": siso.den.tolist(), "poles": pairs(siso.poles),
            "zeros": pairs(siso.zeros),
            "dcgain": None if not np.isfinite(siso.dcgain) else siso.dcgain}
    return doc


def _plot(model: Any, path: str, input_name: str, output_name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    poles = model.poles()
    moving = np.abs(poles[np.abs(poles) > 1e-9])
    w_mid = float(np.median(moving)) if moving.size else 10.0
    omega = np.logspace(np.log10(w_mid) - 2, np.log10(w_mid) + 2, 400)
    resp = model.frequency_response(output_name, input_name, omega)
    zeros = model.zeros(output_name, input_name)
    fig = plt.figure(figsize=(11, 5.5))
    mag = fig.add_subplot(2, 2, 1)
    phase = fig.add_subplot(2, 2, 3, sharex=mag)
    pz = fig.add_subplot(1, 2, 2)
    mag.semilogx(omega, 20 * np.log10(np.maximum(np.abs(resp), 1e-300)))
    mag.set_ylabel(f"|{output_name} / {input_name}| [dB]")
    mag.set_title(f"Bode: {input_name} to {output_name}, t = {model.t:g} s")
    phase.semilogx(omega, np.degrees(np.unwrap(np.angle(resp))))
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel("angular frequency [rad/s]")
    pz.scatter(poles.real, poles.imag, marker="x", label="poles")
    if zeros.size:
        pz.scatter(zeros.real, zeros.imag, marker="o", facecolors="none", edgecolors="C1",
                   label="zeros")
    pz.axhline(0, color="0.6", lw=0.5)
    pz.axvline(0, color="0.6", lw=0.5)
    pz.set_xlabel("real part [1/s]")
    pz.set_ylabel("imaginary part [rad/s]")
    pz.set_title("poles and zeros")
    pz.legend()
    for ax in (mag, phase, pz):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
