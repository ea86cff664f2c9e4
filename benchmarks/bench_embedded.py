"""The cycle and memory table of docs/embedded.md: every control example on a simulated
ATmega328P (16 MHz, simavr) and its software-in-the-loop check.

    PYTHONPATH=src python benchmarks/bench_embedded.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pneumo.export.avr import F_CPU, controller_size, run_trace
from pneumo.export.commands import compare, record_trace

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
#: analogRead of the Uno: 13 ADC clocks at 125 kHz plus overhead, about 112 us each
ANALOG_READ_S = 112e-6


def main() -> None:
    print("| controller | SIL samples, identical | flash, code [B] | state [B] | cycles per "
          "step, mean / worst | worst step [us] | step + 4 analogRead [ms] | fastest scan "
          "(half the CPU spare) [ms] | AVR vs single-precision Python | AVR vs double "
          "Python (its trace) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in sorted(EXAMPLES.glob("*.toml")):
        sil = compare(str(path))
        ctl, inputs, single_out = record_trace(str(path), ["control.precision=single"], 500)
        _, double_in, double_out = record_trace(str(path), [], 500)
        flash, _ = controller_size(ctl)
        run = run_trace(ctl, inputs)
        run_double = run_trace(ctl, double_in)
        worst = run.cycles.max() / F_CPU
        busy = worst + 4 * ANALOG_READ_S
        fastest = max(0.5, math.ceil(busy * 2e4) / 10)
        same = [int(np.sum(np.any(r.outputs[:, :2] != out[:, :2].round().clip(-1, 1),
                                  axis=1)))
                for r, out in ((run, single_out), (run_double, double_out))]
        print(f"| {ctl.name} | {sil.samples}, {'yes' if sil.identical else 'NO'} | {flash} | "
              f"{4 * max(1, len(ctl.states))} | {run.cycles.mean():.0f} / "
              f"{run.cycles.max():.0f} | {worst * 1e6:.0f} | {busy * 1e3:.2f} | {fastest:g} | "
              + " | ".join("yes" if n == 0 else f"{n} of {inputs.shape[0]} differ" for n in same)
              + " |")


if __name__ == "__main__":
    main()
