"""What a worker process of ``pneumo serve`` does with one request: load, check caps, run.

The functions here are plain, picklable and return plain data (never raise for
bad input): a request's error travels back as ``{"ok": False, "status": 400,
"error": message, "key": key}`` with the very message the command line prints
after ``pneumo: error:``.

Each takes ``own``, the controller file of its own the scenario's file names
(:attr:`pneumo.teaching.catalogue.Entry.controller`): besides the built-in
controllers, the only one a request may choose; any other is refused (403)
before it is imported (:mod:`pneumo.teaching.admission`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from pneumo.errors import InputError, SolverError


@dataclass(frozen=True)
class Limits:
    """Caps of one server.

    Attributes
    ----------
    max_time : float
        Longest simulated time a request may ask for [s].
    max_points : int
        Most time samples a run may record (the size of the answer).
    max_body : int
        Largest request body [bytes].
    workers : int
        Worker processes running simulations.
    queue : int
        Most requests running or waiting at once; more are refused (503).
    max_seconds : float
        Wall-clock budget of one run [s]; a run over it has its worker stopped
        and replaced, and is answered 503.
    max_steps : int
        Most solver steps of one run (its ``simulation.max_steps`` is cut to this).
    max_values : int
        Most state values one run may record (steps times states), which bounds
        its memory before it starts.
    max_answer : int
        Largest answer [bytes] (JSON of a run, CSV); a larger one is refused (413).
    body_seconds : float
        Time a client has to send its request body [s].
    max_memory : int or None
        Address space of each worker process [bytes]; a run needing more is
        answered 413 (None: no cap).
    max_queued_client : int
        Most bytes of answers the server holds for one client address that has not
        read them yet; an answer beyond it is refused (503, see
        :mod:`pneumo.teaching.outbox`).
    max_queued : int
        Most bytes of answers held for all clients together; beyond it, 503.
    """

    max_time: float = 20.0
    max_points: int = 100_000
    max_body: int = 64 * 1024
    workers: int = 2
    queue: int = 64
    max_seconds: float = 30.0
    max_steps: int = 200_000
    max_values: int = 10_000_000
    max_answer: int = 32 * 1024 * 1024
    body_seconds: float = 10.0
    max_memory: int | None = 2 * 1024**3
    max_queued_client: int = 32 * 1024 * 1024
    max_queued: int = 128 * 1024 * 1024


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _load(target: str, overrides: list[str], limits: Limits, own: str | None) -> Any:
    from pneumo.teaching.admission import load_admitted
    from pneumo.teaching.limits import bounded

    sim = bounded(load_admitted(target, overrides, own), limits)
    t_end = sim.scenario.simulation.t_end
    if t_end > limits.max_time:
        written = sim.scenario.document.get("simulation", {}).get("t_end", t_end)
        raise InputError("simulation.t_end", written, f"at most {limits.max_time:g} s of "
                         f"simulated time on this server (pneumo serve --max-time)",
                         sim.scenario.source_of("simulation.t_end"))
    return sim


def _run(target: str, overrides: list[str], limits: Limits,
         own: str | None) -> tuple[Any, Any]:
    sim = _load(target, overrides, limits, own)
    result = sim.run()
    if len(result.t) > limits.max_points:
        raise _TooBigError(f"the run recorded {len(result.t)} time samples, more than this "
                      f"server's {limits.max_points} (pneumo serve --max-points); shorten "
                      "simulation.t_end")
    return sim, result


class _TooBigError(Exception):
    pass


def _guard(fn: Any, *args: Any) -> dict[str, Any]:
    from pneumo.teaching.admission import ForeignCodeError

    try:
        return {"ok": True, **fn(*args)}
    except ForeignCodeError as exc:
        return {"ok": False, "status": exc.status, "error": str(exc), "key": exc.key}
    except InputError as exc:
        return {"ok": False, "status": 400, "error": str(exc), "key": exc.key}
    except SolverError as exc:
        return {"ok": False, "status": 422, "error": str(exc), "key": ""}
    except _TooBigError as exc:
        return {"ok": False, "status": 413, "error": str(exc), "key": ""}


def _sized(text: str | bytes, limits: Limits, what: str) -> None:
    size = len(text)
    if size > limits.max_answer:
        raise _TooBigError(f"the {what} would be {size / 2**20:.1f} MiB, more than this "
                           f"server's {limits.max_answer / 2**20:.1f} MiB; shorten "
                           "simulation.t_end")


def _simulate(target: str, overrides: list[str], limits: Limits,
              own: str | None) -> dict[str, Any]:
    from pneumo.teaching.data import teaching_data

    sim, result = _run(target, overrides, limits, own)
    metrics = {k: _clean(v) for k, v in result.metrics().items()}
    answer = {"ok": True, "data": teaching_data(sim, result).to_json(), "metrics": metrics,
              "elapsed_s": result.info.get("elapsed_s"), "samples": len(result.t),
              "commands": [{"t": c.t, "valve": c.valve, "position": c.position}
                           for c in result.commands],
              "positions": {name: list(comp.schedule_names())
                            for name, comp in sim.scenario.components.items()
                            if hasattr(comp, "schedule_names")},
              "control": _control(result)}
    # rendered here, in the worker: the server only passes the bytes on
    body = json.dumps(answer, allow_nan=False).encode()
    _sized(body, limits, "answer")
    return {"body": body}


def _preview(target: str, overrides: list[str], limits: Limits,
             own: str | None) -> dict[str, Any]:
    from pneumo.teaching.data import teaching_data

    sim = _load(target, overrides, limits, own)
    # the plant at rest at t = 0, nothing run: what the page shows before Run
    result = sim.plant().result()
    answer = {"ok": True, "preview": True, "data": teaching_data(sim, result).to_json(),
              "metrics": {}, "elapsed_s": 0.0, "samples": len(result.t), "commands": [],
              "positions": {name: list(comp.schedule_names())
                            for name, comp in sim.scenario.components.items()
                            if hasattr(comp, "schedule_names")},
              "control": None}
    body = json.dumps(answer, allow_nan=False).encode()
    _sized(body, limits, "answer")
    return {"body": body}


def preview(target: str, overrides: list[str], limits: Limits,
            own: str | None = None) -> dict[str, Any]:
    """The circuit and the cylinder at rest, as :func:`simulate` answers, without a run."""
    return _guard(_preview, target, overrides, limits, own)


def _control(result: Any) -> dict[str, Any] | None:
    """The controller's set-point over time and the quantity it controls, for the scopes."""
    key = result.roles.get("setpoint")
    if key is None:
        return None
    dimension = str(result.info.get("setpoint_dimension", "none"))
    measured = {"length": "x", "velocity": "v", "force": "F_drive"}.get(dimension)
    return {"setpoint": result[key].tolist(), "dimension": dimension,
            "unit": result.signals[key].unit, "controller": result.info.get("controller"),
            "measured": (result[result.roles[measured]].tolist()
                         if measured in result.roles else None)}


def simulate(target: str, overrides: list[str], limits: Limits,
             own: str | None = None) -> dict[str, Any]:
    """Run a scenario for the page: the cut-away's signals, metrics and valve commands."""
    return _guard(_simulate, target, overrides, limits, own)


def _csv(target: str, overrides: list[str], limits: Limits,
         own: str | None) -> dict[str, Any]:
    from pneumo.io.output import csv_text

    sim, result = _run(target, overrides, limits, own)
    # about 20 bytes per value: refuse before rendering a CSV too large to send
    estimate = 20 * len(result.t) * (1 + len(result.signals))
    if estimate > limits.max_answer:
        raise _TooBigError(f"the CSV would be about {estimate / 2**20:.0f} MiB, more than "
                           f"this server's {limits.max_answer / 2**20:.1f} MiB; shorten "
                           "simulation.t_end")
    text = csv_text(result)
    _sized(text, limits, "CSV")
    return {"text": text, "name": sim.name}


def csv(target: str, overrides: list[str], limits: Limits,
        own: str | None = None) -> dict[str, Any]:
    """Run a scenario and return every signal as the CSV text of ``pneumo run --csv``."""
    return _guard(_csv, target, overrides, limits, own)


def _toml(target: str, overrides: list[str], limits: Limits,
          own: str | None) -> dict[str, Any]:
    from pneumo.studies.tomlout import dumps

    sim = _load(target, overrides, limits, own)
    doc = sim.scenario.document
    header = (f"{sim.name}: written by pneumo serve from '{target}'"
              + (" with\n  --set " + "\n  --set ".join(overrides) if overrides else "")
              + f"\nrun it with: pneumo run {sim.name}.toml")
    return {"text": dumps(doc, header), "name": sim.name}


def scenario_file(target: str, overrides: list[str], limits: Limits,
                  own: str | None = None) -> dict[str, Any]:
    """The scenario with its overrides applied, as a TOML file that ``pneumo run`` accepts."""
    return _guard(_toml, target, overrides, limits, own)


def _schematic(target: str, overrides: list[str], limits: Limits,
               own: str | None) -> dict[str, Any]:
    from pneumo.schematic import diagram_of, to_svg

    sim = _load(target, overrides, limits, own)
    text = to_svg(diagram_of(sim))
    _sized(text, limits, "diagram")
    return {"text": text, "name": sim.name}


def schematic(target: str, overrides: list[str], limits: Limits,
              own: str | None = None) -> dict[str, Any]:
    """The scenario's circuit diagram as the SVG that ``pneumo schematic`` writes."""
    return _guard(_schematic, target, overrides, limits, own)


def _check(target: str, overrides: list[str], limits: Limits,
           own: str | None) -> dict[str, Any]:
    # what a run refuses before it starts, validation refuses too
    _load(target, overrides, limits, own).check()
    return {}


def validate(target: str, overrides: list[str], limits: Limits,
             own: str | None = None) -> dict[str, Any]:
    """Load the scenario with its overrides (no run): ``ok`` or the command line's error."""
    return _guard(_check, target, overrides, limits, own)


def schema(target: str) -> dict[str, Any]:
    """The form of a scenario (see :func:`pneumo.teaching.schema.form_schema`)."""
    from pneumo.io.scenario import load_scenario
    from pneumo.simulation import resolve
    from pneumo.teaching.schema import form_schema

    def build() -> dict[str, Any]:
        return {"form": form_schema(load_scenario(resolve(target), source=target))}

    return _guard(build)


def ready() -> bool:
    """Nothing: submitted once per worker to start the pool's processes."""
    return True


def warm_up() -> None:
    """Load the compiled kernel in a fresh worker so that its first request is not slow."""
    from pneumo.simulation import load

    load("S1").run()
