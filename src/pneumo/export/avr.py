"""Processor in the loop on a simulated Arduino: the generated C on an ATmega328P in simavr.

The controller is compiled with Debian's gcc-avr for the Uno's ATmega328P; a
harness replays a sensor trace recorded from a simulation (stored in flash),
calls the step once per sample, times it with timer 1 (one count per CPU cycle)
and prints the commands over the UART, which simavr shows.  On the AVR
``double`` is a 32-bit float, so this also checks that float rounding flips no
command on that trace.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumo.export.codegen import Controller, c_files, identifier

MCU = "atmega328p"
F_CPU = 16_000_000
FLASH_BYTES = 32 * 1024
RAM_BYTES = 2 * 1024
AVR_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-Os", f"-mmcu={MCU}",
             f"-DF_CPU={F_CPU}UL")
#: duty is printed in steps of 1e-4
DUTY_SCALE = 10_000


class ToolMissingError(RuntimeError):
    """A Debian package the processor-in-the-loop run needs is not installed."""


def tools() -> dict[str, str]:
    """Paths of avr-gcc, avr-size and simavr; :class:`ToolMissingError` names a missing one."""
    out = {}
    for tool, package in (("avr-gcc", "gcc-avr"), ("avr-size", "binutils-avr"),
                          ("simavr", "simavr")):
        path = shutil.which(tool)
        if path is None:
            raise ToolMissingError(f"{tool} not found: install the Debian package '{package}' "
                              "(and avr-libc)")
        out[tool] = path
    return out


@dataclass
class AvrRun:
    """What the ATmega328P did with a trace."""

    flash: int
    ram: int
    outputs: np.ndarray
    cycles: np.ndarray


def _harness(ctl: Controller, trace: np.ndarray) -> str:
    base = f"pn_{identifier(ctl.name)}"
    rows = ",\n".join("    {" + ", ".join(f"{v:.9g}" for v in row) + "}" for row in trace)
    return f"""/* replays a sensor trace through {base}_step and reports over the UART */
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>
#include <stdlib.h>
#include "{base}.h"

#define N_ROWS {trace.shape[0]}
static const float trace[N_ROWS][{trace.shape[1]}] PROGMEM = {{
{rows}
}};

static void put(char c) {{ while (!(UCSR0A & (1 << UDRE0))) {{}} UDR0 = c; }}
static void text(const char *s) {{ while (*s) put(*s++); }}
static void number(long v) {{ char buf[12]; ltoa(v, buf, 10); text(buf); }}

int main(void)
{{
    static {base}_state state;
    pn_real i[{trace.shape[1]}];
    pn_real o[3];
    unsigned int k, j, t0, t1;
    UCSR0B = (1 << TXEN0);
    TCCR1A = 0;
    TCCR1B = (1 << CS10);  /* timer 1 counts CPU cycles */
    {base}_init(&state);
    for (k = 0; k < N_ROWS; ++k) {{
        for (j = 0; j < {trace.shape[1]}; ++j) {{
            i[j] = pgm_read_float(&trace[k][j]);
        }}
        t0 = TCNT1;
        {base}_step(&state, i, o);
        t1 = TCNT1;
        number((long)(o[0] < -0.5 ? -1 : (o[0] > 0.5 ? 1 : 0))); put(' ');
        number((long)(o[1] < -0.5 ? -1 : (o[1] > 0.5 ? 1 : 0))); put(' ');
        number((long)(o[2] * {DUTY_SCALE}.0 + 0.5)); put(' ');
        number((long)(unsigned int)(t1 - t0)); put('\\n');
    }}
    text("done\\n");
    cli();
    sleep_cpu();
    return 0;
}}
"""


def run_trace(ctl: Controller, trace: np.ndarray, folder: Path | None = None) -> AvrRun:
    """Compile for the ATmega328P, run ``trace`` (rows of the 9 inputs) on simavr."""
    paths = tools()
    with tempfile.TemporaryDirectory(prefix="pneumo-avr-") as scratch:
        work = folder or Path(scratch)
        for name, text in c_files(ctl).items():
            (work / name).write_text(text)
        (work / "harness.c").write_text(_harness(ctl, trace))
        source = next(p for p in work.glob("pn_*.c"))
        elf = work / "harness.elf"
        proc = subprocess.run([paths["avr-gcc"], *AVR_FLAGS, "-o", str(elf), str(source),
                               str(work / "harness.c")], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"avr-gcc refused the generated C:\n{proc.stderr}")
        flash, ram = _sizes(paths["avr-size"], elf)
        sim = subprocess.run([paths["simavr"], "-m", MCU, "-f", str(F_CPU), str(elf)],
                             capture_output=True, text=True, timeout=300)
    lines = [re.sub(r"\x1b\[[0-9;]*m", "", line).strip().rstrip(".")
             for line in (sim.stdout + sim.stderr).splitlines()]
    rows = [line.split() for line in lines if re.fullmatch(r"-?\d+ -?\d+ -?\d+ \d+", line)]
    if "done" not in lines or len(rows) != trace.shape[0]:
        raise RuntimeError(f"simavr did not run the whole trace ({len(rows)} of "
                           f"{trace.shape[0]} rows):\n{sim.stdout[-2000:]}{sim.stderr[-2000:]}")
    data = np.array(rows, dtype=float)
    outputs = np.column_stack((data[:, 0], data[:, 1], data[:, 2] / DUTY_SCALE))
    return AvrRun(flash, ram, outputs, data[:, 3])


def controller_size(ctl: Controller) -> tuple[int, int]:
    """Flash and static RAM of the controller alone, compiled for the ATmega328P [bytes]
    (its object file: code and constants, state and data; without the harness)."""
    paths = tools()
    with tempfile.TemporaryDirectory(prefix="pneumo-avr-") as scratch:
        work = Path(scratch)
        for name, text in c_files(ctl).items():
            (work / name).write_text(text)
        source = next(p for p in work.glob("pn_*.c"))
        obj = work / "controller.o"
        proc = subprocess.run([paths["avr-gcc"], *AVR_FLAGS, "-c", "-o", str(obj),
                               str(source)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"avr-gcc refused the generated C:\n{proc.stderr}")
        return _sizes(paths["avr-size"], obj)


def _sizes(avr_size: str, elf: Path) -> tuple[int, int]:
    """Flash (text + data) and RAM (data + bss) of an ELF [bytes]."""
    out = subprocess.run([avr_size, "-A", str(elf)], capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    flash = sizes.get(".text", 0) + sizes.get(".data", 0)
    ram = sizes.get(".data", 0) + sizes.get(".bss", 0)
    return flash, ram
