"""The solenoid stage of the generated block: from commands and duty to energised coils.

The simulated loop turns a controller's outputs into valve positions with its valve
drivers (:mod:`pneumo.control.actuation`, :meth:`pneumo.control.loop.ControlledRun._apply`):
without PWM every scan's command switches the valve (held at least ``min_on_time``;
a 0 keeps a valve that has no centre where it is); with PWM, at the scan that starts
each ``pwm_period``, the command is held ``duty * pwm_period`` (in steps of
``pwm_resolution``, none shorter than one step or ``min_on_time``), then the valve
returns to its closed centre.  :func:`solenoid_step` does the same in the export
subset, so the generated C and Structured Text do it in the block: one BOOL per
solenoid, energised while its position is commanded, sampled at the scans, and the
pulse's exact on-time [s] for an output timed in hardware.

The spool's own delay and travel are the valve's; they are not in the block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.control.interface import slots

#: the stage's settings: whether the duty is used, the PWM's period and resolution [s], the
#: minimum on-time [s], whether each valve has a centre (a 0 moves it there) and the code
#: of each valve's position at the start
STAGE_P = slots("pwm", "period", "resolution", "min_on", "centre_A", "centre_B", "initial_A",
                "initial_B")
#: its state: set up, PWM periods begun, the last one's start [s] and on-time [s], the code
#: each valve is at and since when [s]
STAGE_S = slots("ready", "periods", "t_start", "on_time", "code_A", "code_B", "since_A",
                "since_B")
#: its inputs: the controller's time and scan inputs and its three outputs
STAGE_I = slots("t", "dt", "command_A", "command_B", "duty")
#: its outputs: one per solenoid (1 energised), then the on-time of the PWM period [s]
STAGE_O = slots("A_plus", "A_minus", "B_plus", "B_minus", "on_time")

def solenoid_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """One scan of the solenoid stage (slots ``STAGE_P``, ``STAGE_S``, ``STAGE_I``,
    ``STAGE_O``); ``floor`` is applied to non-negative values only (ST's TRUNC).

    Written with few statements: it is translated into every block, and a PLC's
    compiler (and the tests' ST parser) reads it every time.
    """
    t = i[STAGE_I.t]
    if s[STAGE_S.ready] == 0.0:
        s[STAGE_S.ready] = 1.0
        s[STAGE_S.code_A] = p[STAGE_P.initial_A]
        s[STAGE_S.code_B] = p[STAGE_P.initial_B]
        # never switched: the first command is not held back by the minimum on-time
        s[STAGE_S.since_A] = -1.0e9
        s[STAGE_S.since_B] = -1.0e9
    # the command codes, as the loop rounds them
    code_A = 1.0 if i[STAGE_I.command_A] > 0.5 else (-1.0 if i[STAGE_I.command_A] < -0.5
                                                     else 0.0)
    code_B = 1.0 if i[STAGE_I.command_B] > 0.5 else (-1.0 if i[STAGE_I.command_B] < -0.5
                                                     else 0.0)
    on = 1.0
    if p[STAGE_P.pwm] < 0.5:
        # a valve stays where it is on a 0 without a centre, or within its minimum on-time
        if not ((code_A == 0.0 and p[STAGE_P.centre_A] < 0.5) or code_A == s[STAGE_S.code_A]
                or t - s[STAGE_S.since_A] < p[STAGE_P.min_on]):
            s[STAGE_S.code_A] = code_A
            s[STAGE_S.since_A] = t
        if not ((code_B == 0.0 and p[STAGE_P.centre_B] < 0.5) or code_B == s[STAGE_S.code_B]
                or t - s[STAGE_S.since_B] < p[STAGE_P.min_on]):
            s[STAGE_S.code_B] = code_B
            s[STAGE_S.since_B] = t
    else:
        # a period starts at the scan nearest each multiple of the period, as in the loop
        if t > s[STAGE_S.periods] * p[STAGE_P.period] - 0.5 * i[STAGE_I.dt]:
            s[STAGE_S.periods] = s[STAGE_S.periods] + 1.0
            s[STAGE_S.t_start] = t
            width = floor(min(1.0, max(0.0, i[STAGE_I.duty])) * p[STAGE_P.period]
                          / p[STAGE_P.resolution] + 0.5) * p[STAGE_P.resolution]
            # none shorter than a step or the minimum on-time: the closed centre instead
            short = width < max(p[STAGE_P.resolution], p[STAGE_P.min_on])
            s[STAGE_S.on_time] = 0.0 if short else width
            s[STAGE_S.code_A] = 0.0 if short else code_A
            s[STAGE_S.code_B] = 0.0 if short else code_B
        # a pulse that ends at a scan instant has ended at that scan (1e-6 of a scan allows
        # for the rounding of t - t_start)
        on = 1.0 if t - s[STAGE_S.t_start] < s[STAGE_S.on_time] - 1e-6 * i[STAGE_I.dt] else 0.0
    o[STAGE_O.A_plus] = 1.0 if s[STAGE_S.code_A] > 0.5 and on > 0.5 else 0.0
    o[STAGE_O.A_minus] = 1.0 if s[STAGE_S.code_A] < -0.5 and on > 0.5 else 0.0
    o[STAGE_O.B_plus] = 1.0 if s[STAGE_S.code_B] > 0.5 and on > 0.5 else 0.0
    o[STAGE_O.B_minus] = 1.0 if s[STAGE_S.code_B] < -0.5 and on > 0.5 else 0.0
    o[STAGE_O.on_time] = s[STAGE_S.on_time]


def floor(x: float) -> float:
    """``math.floor`` as a float (the stage's quantisation of the on-time)."""
    return float(math.floor(x))


@dataclass(frozen=True)
class Stage:
    """The stage's settings for one scenario and the names of its solenoids.

    ``coils`` names the solenoid of each of ``STAGE_O``'s first outputs that the
    valves have (two per valve: the positions of codes +1 and -1), with what it does.
    """

    values: tuple[float, ...]
    coils: tuple[tuple[str, str], ...]

    @property
    def pwm(self) -> bool:
        """Whether the duty is used."""
        return self.values[STAGE_P.pwm] > 0.5


def default_stage(arrangement: str = "single", pwm: bool = False, period: float = 10e-3,
                  resolution: float = 0.1e-3) -> Stage:
    """The stage of valves with a centre, starting there, named by command."""
    coils: tuple[tuple[str, str], ...] = (("A_plus", "command_A = +1"),
                                          ("A_minus", "command_A = -1"))
    if arrangement == "pair":
        coils += (("B_plus", "command_B = +1"), ("B_minus", "command_B = -1"))
    return Stage((1.0 if pwm else 0.0, period, resolution, 0.0, 1.0, 1.0, 0.0, 0.0), coils)


def stage_of(control: Any) -> Stage:
    """The stage of a scenario's controlled run (:class:`pneumo.control.loop.ControlledRun`)."""
    actuation = control.settings.actuation
    centre, initial = [1.0, 1.0], [0.0, 0.0]
    coils: list[tuple[str, str]] = []
    for k, driver in enumerate(control.drivers):
        chamber = "AB"[k]
        if driver.analogue:
            # a proportional valve: no solenoids, its spool command is out_command_A
            continue
        centre[k] = 1.0 if 0 in driver.codes else 0.0
        by_position = {position: code for code, position in driver.codes.items()}
        initial[k] = float(by_position.get(driver.initial, 0))
        for code, sign in ((1, "plus"), (-1, "minus")):
            position = driver.codes[code]
            coils.append((f"{identifier_part(driver.name)}_{identifier_part(position)}",
                          f"solenoid of '{driver.name}' to {position} "
                          f"({chamber}_{sign}: command_{chamber} = {code:+d})"))
    values = (1.0 if control.spec.pwm else 0.0, float(actuation.pwm_period),
              float(actuation.pwm_resolution), float(actuation.min_on_time), *centre, *initial)
    return Stage(values, tuple(coils))


def identifier_part(text: str) -> str:
    """``text`` with every character that is not a letter or digit made ``_``."""
    return "".join(ch if ch.isalnum() else "_" for ch in text)
