"""The controller's view of a run as signals: what it measured and what it commanded."""

from __future__ import annotations

import numpy as np

from pneumo.control.interface import INPUT_NAMES, OUTPUT_NAMES
from pneumo.control.loop import SampleLog
from pneumo.results.result import Command, Result, Signal

_UNITS = {"x": "m", "pA": "Pa", "pB": "Pa", "p_supply": "Pa", "limit_retracted": "-",
          "limit_extended": "-"}
_SETPOINT_UNITS = {"length": "m", "velocity": "m/s", "force": "N", "none": "-"}


def add_control_signals(result: Result, log: SampleLog, controller: str, dimension: str,
                        commands: list[Command], stroke: float) -> None:
    """Add the sampled inputs and outputs, held between samples, to ``result``."""
    rows = np.searchsorted(log.t, result.t, side="right") - 1
    rows = np.clip(rows, 0, log.t.size - 1)

    def add(name: str, unit: str, values: np.ndarray, text: str) -> None:
        result.signals[name] = Signal(name, unit, np.ascontiguousarray(values[rows]), text)

    for k, name in enumerate(INPUT_NAMES):
        if name in ("t", "dt"):
            continue
        if name == "setpoint":
            add("control.setpoint", _SETPOINT_UNITS[dimension], log.inputs[:, k],
                f"set-point of the {controller} controller")
        else:
            add(f"control.{name}_measured", _UNITS[name], log.inputs[:, k],
                f"{name} as the controller read it (resolution, noise, delay)")
    for k, name in enumerate(OUTPUT_NAMES):
        add(f"control.{name}", "-", log.outputs[:, k], f"controller output {name}")
    result.roles["setpoint"] = "control.setpoint"
    result.info.update(controller=controller, setpoint_dimension=dimension, stroke=stroke,
                       valve_switches=log.switches, samples=int(log.t.size))
    result.commands = sorted([*result.commands, *commands], key=lambda c: c.t)
