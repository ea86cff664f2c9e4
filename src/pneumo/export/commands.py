"""``pneumo export-controller`` and ``pneumo sil``: generated code, and proof it behaves
exactly as the Python controller did."""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pneumo.errors import InputError
from pneumo.export.codegen import Controller, c_files, identifier, structured_text

TARGETS = ("c", "arduino", "st")


def controller_of(sim: Any, key: str = "FILE") -> Controller:
    """The controller of a loaded simulation, with its scenario's parameters."""
    control = sim.control
    if control is None:
        raise InputError(key, sim.name, "a scenario with a [control] table (see "
                         "examples/control)", sim.scenario.source)
    from pneumo.export.solenoids import stage_of

    spec = control.spec
    return Controller(spec.name, spec.step, spec.params, control.params.copy(), spec.states,
                      control.settings.scan, spec.dimensions, spec.setpoint, stage_of(control))


def add_commands(sub: Any) -> None:
    """The ``export-controller`` and ``sil`` subcommands."""
    exp = sub.add_parser(
        "export-controller", help="generate C, an Arduino sketch or Structured Text",
        description="Generate the scenario's controller as C99 (.h and .c), as an Arduino "
        "Uno sketch, or as an IEC 61131-3 FUNCTION_BLOCK: the scenario's parameters are "
        "the tunables' starting values, the solenoid outputs (with PWM) are done in the "
        "block.")
    exp.add_argument("scenario", metavar="FILE", help="a scenario with a [control] table")
    exp.add_argument("--target", choices=TARGETS, required=True, help="c, arduino or st")
    exp.add_argument("-o", "--output", metavar="DIR", required=True,
                     help="folder to write into (created if missing)")
    exp.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    exp.set_defaults(handler=_export)
    sil = sub.add_parser(
        "sil", help="software in the loop: the generated C against the Python controller",
        description="Generate the controller's C, compile it with gcc (-std=c99 -Wall -Wextra "
        "-Werror -O2) into a shared library, run the scenario with it in place of the Python "
        "controller and compare the valve commands at every sample and every figure of "
        "merit.  Exit 0 only if every command is identical and every figure agrees to 1e-9.")
    sil.add_argument("scenario", metavar="FILE", help="a scenario with a [control] table")
    sil.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    sil.set_defaults(handler=_sil)
    pil = sub.add_parser(
        "pil", help="processor in the loop: the generated C on a simulated ATmega328P",
        description="Compile the controller for the Arduino Uno's ATmega328P (gcc-avr), "
        "replay a sensor trace recorded from the scenario's simulation on simavr, and "
        "compare its commands with the Python controller's; report flash, RAM and cycles "
        "per step.  Needs the Debian packages gcc-avr, avr-libc and simavr.")
    pil.add_argument("scenario", metavar="FILE", help="a scenario with a [control] table")
    pil.add_argument("--samples", type=int, default=500,
                     help="scans of the trace (from the start of the run; default 500)")
    pil.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    pil.set_defaults(handler=_pil)


def _export(args: argparse.Namespace) -> int:
    from pneumo.export.arduino import sketch
    from pneumo.io.output import write_atomic
    from pneumo.io.paths import check_output_folder
    from pneumo.simulation import load

    out = check_output_folder("-o", args.output)
    ctl = controller_of(load(args.scenario, args.overrides))
    if args.target == "c":
        files = c_files(ctl)
    elif args.target == "st":
        files = {f"FB_{identifier(ctl.name)}.st": structured_text(ctl)}
    else:
        sim = load(args.scenario, args.overrides)
        files = sketch(ctl, sim)
    out.mkdir(exist_ok=True)
    for name, text in files.items():
        data = text.encode()

        def write(fh: Any, data: bytes = data) -> None:
            fh.write(data)

        write_atomic(out / name, write)
        print(f"wrote {out / name}")
    return 0


@dataclasses.dataclass
class Comparison:
    """The outcome of a software-in-the-loop run."""

    samples: int
    mismatched_samples: int
    first_mismatch_t: float | None
    figures: dict[str, tuple[float | None, float | None]]
    disagreeing: list[str]

    @property
    def identical(self) -> bool:
        """Every command identical and every figure within 1e-9."""
        return self.mismatched_samples == 0 and not self.disagreeing


def compare(path: str, overrides: list[str] | None = None) -> Comparison:
    """Run ``path`` with the Python controller and with its compiled C; compare."""
    from pneumo.export.sil import c_step
    from pneumo.simulation import load

    overrides = overrides or []
    python_sim = load(path, overrides)
    ctl = controller_of(python_sim)
    py_out: list[np.ndarray] = []
    c_out: list[np.ndarray] = []
    python_sim.control.spec = dataclasses.replace(  # type: ignore[union-attr]
        python_sim.control.spec, step=_recording(ctl.step, py_out))  # type: ignore[union-attr]
    # the Python loop: a recording wrapper around the step is no compiled function
    python_metrics = python_sim.run(loop="python").metrics()
    c_sim = load(path, overrides)
    step, scratch = c_step(ctl)
    try:
        c_sim.control.spec = dataclasses.replace(  # type: ignore[union-attr]
            c_sim.control.spec, step=_recording(step, c_out))  # type: ignore[union-attr]
        c_metrics = c_sim.run(loop="python").metrics()
    finally:
        scratch.cleanup()
    scan = ctl.scan
    mismatched = [k for k, (a, b) in enumerate(zip(py_out, c_out, strict=False))
                  if not np.array_equal(a, b)]
    if len(py_out) != len(c_out):
        mismatched.append(min(len(py_out), len(c_out)))
    figures = {k: (python_metrics.get(k), c_metrics.get(k)) for k in python_metrics}
    disagreeing = [k for k, (a, b) in figures.items() if not _agree(a, b)]
    return Comparison(len(py_out), len(mismatched),
                      mismatched[0] * scan if mismatched else None, figures, disagreeing)


def _recording(step: Callable[..., None], log: list[np.ndarray],
               inputs: list[np.ndarray] | None = None) -> Callable[..., None]:
    def recorded(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        if inputs is not None:
            inputs.append(i.copy())
        step(p, s, i, o)
        log.append(o.copy())

    return recorded


def record_trace(path: str, overrides: list[str] | None = None, samples: int = 500
                 ) -> tuple[Controller, np.ndarray, np.ndarray]:
    """The controller, and its inputs and outputs over the first ``samples`` scans of a run."""
    from pneumo.control.precision import single_precision
    from pneumo.simulation import load

    sim = load(path, overrides or [])
    ctl = controller_of(sim)
    ins: list[np.ndarray] = []
    outs: list[np.ndarray] = []
    single = sim.control.settings.precision == "single"  # type: ignore[union-attr]
    recorded = _recording(single_precision(ctl.step) if single else ctl.step, outs, ins)
    recorded.single_precision = single  # type: ignore[attr-defined]
    sim.control.spec = dataclasses.replace(  # type: ignore[union-attr]
        sim.control.spec, step=recorded)  # type: ignore[union-attr]
    sim.run(loop="python")
    return ctl, np.array(ins[:samples]), np.array(outs[:samples])


def _agree(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b)) or a == b


def _sil(args: argparse.Namespace) -> int:
    result = compare(args.scenario, args.overrides)
    print(f"software in the loop: {result.samples} samples compared, "
          f"{result.mismatched_samples} with a different command")
    if result.first_mismatch_t is not None:
        print(f"  first difference at t = {result.first_mismatch_t:.4f} s")
    for key in result.disagreeing:
        a, b = result.figures[key]
        print(f"  {key}: Python {a!r}, C {b!r}")
    print("identical" if result.identical else "DIFFERENT")
    return 0 if result.identical else 1




def _pil(args: argparse.Namespace) -> int:
    from pneumo.export.avr import (
        F_CPU,
        FLASH_BYTES,
        RAM_BYTES,
        ToolMissingError,
        controller_size,
        run_trace,
    )
    from pneumo.export.solenoids import STAGE_P, STAGE_S

    if not 1 <= args.samples <= 600:
        raise InputError("--samples", args.samples, "1 to 600 (the trace lives in the Uno's "
                         "32 KB of flash)")
    # the reference run computes in single precision, as the AVR does (docs/embedded.md)
    ctl, inputs, outputs = record_trace(args.scenario, [*args.overrides,
                                                        "control.precision=single"],
                                        args.samples)
    try:
        flash, ram = controller_size(ctl)
        run = run_trace(ctl, inputs)
    except ToolMissingError as exc:
        raise InputError("pil", None, str(exc)) from None
    expected = np.column_stack((np.sign(np.round(outputs[:, 0])),
                                np.sign(np.round(outputs[:, 1])),
                                np.floor(outputs[:, 2] * 10_000 + 0.5) / 10_000))
    commands_differ = int(np.sum(np.any(run.outputs[:, :2] != expected[:, :2], axis=1)))
    duty_diff = float(np.max(np.abs(run.outputs[:, 2] - expected[:, 2])))
    worst = int(run.cycles.max())
    print(f"processor in the loop: {ctl.name} on an ATmega328P at {F_CPU / 1e6:g} MHz "
          f"(simavr), {inputs.shape[0]} scans of a recorded trace")
    # float on the AVR: the state, the tunable parameters, the solenoid stage's settings and state
    state = 4 * (max(1, len(ctl.states)) + max(1, len(ctl.params)) + len(STAGE_P) + len(STAGE_S))
    trace = 4 * inputs.size
    print(f"  controller code: {flash} bytes of flash; with the float routines, the UART "
          f"harness and the {trace}-byte trace the test program takes {run.flash} bytes "
          f"({100 * run.flash / FLASH_BYTES:.1f} % of 32 KB)")
    print(f"  RAM: the controller's state struct (state, tunables, solenoid stage) is {state} "
          f"bytes (+{ram} static); the whole test "
          f"program uses {run.ram} bytes of static RAM ({100 * run.ram / RAM_BYTES:.1f} % of "
          "2 KB)")
    print(f"  cycles per step: mean {run.cycles.mean():.0f}, worst {worst} "
          f"({worst / F_CPU * 1e6:.0f} us): fits a scan of "
          f"{max(0.5, math.ceil(worst / F_CPU * 2e4) / 10):g} ms with half the CPU to spare")
    print(f"  commands different from Python: {commands_differ}; largest duty difference "
          f"{duty_diff:.4g}")
    return 0 if commands_differ == 0 else 1
