"""The cycle and memory table of docs/embedded.md: every control example on a simulated
ATmega328P (16 MHz, simavr) and its software-in-the-loop check.

    PYTHONPATH=src python benchmarks/bench_embedded.py
"""

from __future__ import annotations

import math
from pathlib import Path

from pneumo.export.avr import F_CPU, controller_size, run_trace
from pneumo.export.commands import compare, record_trace

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
#: analogRead of the Uno: 13 ADC clocks at 125 kHz plus overhead, about 112 us each
ANALOG_READ_S = 112e-6


def main() -> None:
    print("| controller | SIL samples | SIL identical | flash, code [B] | state [B] | cycles "
          "per step, mean / worst | worst step [us] | fastest scan, step only [ms] | with "
          "4 analogRead [ms] | PIL commands equal |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in sorted(EXAMPLES.glob("*.toml")):
        sil = compare(str(path))
        ctl, inputs, outputs = record_trace(str(path), [], 500)
        flash, _ = controller_size(ctl)
        run = run_trace(ctl, inputs)
        worst = run.cycles.max() / F_CPU
        equal = bool((run.outputs[:, :2] == (outputs[:, :2].round().clip(-1, 1))).all())
        # half the scan for the controller, the rest for the I/O and margin
        step_only = max(0.5, math.ceil(worst * 2e4) / 10)
        with_io = max(0.5, math.ceil((worst + 4 * ANALOG_READ_S) * 2e4) / 10)
        print(f"| {ctl.name} | {sil.samples} | {'yes' if sil.identical else 'NO'} | {flash} | "
              f"{4 * max(1, len(ctl.states))} | {run.cycles.mean():.0f} / "
              f"{run.cycles.max():.0f} | {worst * 1e6:.0f} | {step_only:g} | {with_io:g} | "
              f"{'yes' if equal else 'NO'} |")


if __name__ == "__main__":
    main()
