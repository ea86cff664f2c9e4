"""Scenario files: TOML read, ``--set`` overrides applied, everything validated into SI once.

A scenario is a set of named components, the connections that join their
ports, valve schedules and a few global settings.  Errors are
:class:`~pneumo.errors.InputError` naming the file (or ``--set``), the key,
the value and what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import tomllib
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, ValidationError

from pneumo.components import COMPONENT_TYPES, Component
from pneumo.components.base import Params, Schedule
from pneumo.control.config import ControlSettings
from pneumo.errors import InputError
from pneumo.params.quantities import (
    Density,
    Duration,
    GasConstant,
    HeatCapacityRatio,
    LaminarRatio,
    Pressure,
    Temperature,
    Tolerance,
)
from pneumo.physics.catalogue import FORMS as _FLOW_FORMS
from pneumo.physics.constants import B_LAMINAR, GAMMA_AIR, P_ANR, R_AIR, RHO_ANR, T_ANR

SECTIONS = ("scenario", "simulation", "gas", "ambient", "flow_reference", "components",
            "circuit", "schedule", "control")


#: the most steps a run may take, summed over its pieces (see :mod:`pneumo.budget`)
MAX_STEPS = 10_000_000


class ScenarioInfo(Params):
    """Name and description shown in summaries."""

    name: str = "scenario"
    description: str = ""


class SimulationSettings(Params):
    """End time [s], solver (``fast`` or ``reference``), relative tolerance, largest step [s]
    (default ``t_end / 100``) and the most steps the whole run may take (see
    :mod:`pneumo.budget`)."""

    t_end: Duration = 1.0
    solver: Literal["fast", "reference"] = "fast"
    rtol: Tolerance = 1e-6
    max_step: Duration | None = None
    max_steps: int = Field(default=2_000_000, ge=10, le=MAX_STEPS)


class GasSettings(Params):
    """Ideal gas: R [J/(kg K)], cp/cv, and the default thermal model of every volume."""

    R: GasConstant = R_AIR
    gamma: HeatCapacityRatio = GAMMA_AIR
    thermal: Literal["adiabatic", "isothermal", "wall"] = "adiabatic"


class AmbientSettings(Params):
    """The atmosphere: absolute pressure [Pa] and temperature [K]."""

    p: Pressure = P_ANR
    T: Temperature = T_ANR


class FlowReference(Params):
    """Reference atmosphere of the flow laws (ISO 8778) and the laminar-region ratio."""

    rho0: Density = RHO_ANR
    T0: Temperature = T_ANR
    b_laminar: LaminarRatio = B_LAMINAR
    #: the flow law of every restriction that names none (the seed's Eq. 9 is "seed")
    law: Literal["iso6358", "nozzle", "seed"] = "iso6358"


class CircuitSettings(Params):
    """Connections: each a list of ``component.port`` joined at one junction."""

    connections: list[list[str]] = Field(min_length=1)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, every number in SI."""

    source: str
    info: ScenarioInfo
    simulation: SimulationSettings
    gas: GasSettings
    ambient: AmbientSettings
    flow_reference: FlowReference
    components: dict[str, Component[Any]]
    connections: list[list[str]]
    schedule: dict[str, Schedule]
    document: dict[str, Any]
    set_keys: frozenset[str] = frozenset()
    #: the ``[control]`` table, validated (None when the scenario has none)
    control: ControlSettings | None = None

    def source_of(self, key: str) -> str:
        """Where the value at ``key`` came from: the file, ``--set``, or both."""
        return source_of(key, self.set_keys, self.source)


#: deepest nesting of tables and arrays a scenario may have (the examples need 4)
MAX_DEPTH = 16


def nesting_depth(value: Any, limit: int = MAX_DEPTH) -> int:
    """How deep tables and arrays nest in ``value`` (a scalar is 0), counted up to ``limit + 1``.

    Iterative, so a hostile document cannot exhaust the interpreter's stack.

    >>> nesting_depth({"a": [1, {"b": 2}]}), nesting_depth(3)
    (3, 0)
    """
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list):
            depth += 1
            deepest = max(deepest, depth)
            if depth > limit:
                return depth
            stack.extend((child, depth) for child in
                         (item.values() if isinstance(item, dict) else item))
    return deepest


def _check_depth(value: Any, key: str, source: str) -> None:
    if nesting_depth(value) > MAX_DEPTH:
        raise InputError(key, None, f"tables and arrays nested more than {MAX_DEPTH} deep; "
                         "a scenario needs at most a few levels", source)


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a syntax error becomes an :class:`InputError` naming the file."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("", None, "no such file; give a scenario file or the name of a "
                         "built-in scenario (see 'pneumo presets')", str(path)) from None
    except IsADirectoryError:
        raise InputError("", None, "a folder, not a scenario file", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("", None, f"not valid TOML: {exc}", str(path)) from None
    except UnicodeDecodeError:
        raise InputError("", None, "not UTF-8 text; a scenario file is TOML in UTF-8",
                         str(path)) from None
    except RecursionError:
        raise InputError("", None, f"not a scenario: tables and arrays nested more than "
                         f"{MAX_DEPTH} deep", str(path)) from None
    _check_depth(doc, "", str(path))
    return doc


def apply_overrides(
    doc: dict[str, Any], overrides: Iterable[str]
) -> tuple[dict[str, Any], set[str]]:
    """Apply ``KEY=VALUE`` overrides to a copy of ``doc``; returns it and the keys set.

    VALUE is read as a TOML value when it is one (``20``, ``"80 mm"``, ``true``),
    otherwise as a plain string (``80 mm``).  The returned keys include every
    table the overrides created, so errors there are attributed to ``--set``.
    """
    doc = copy.deepcopy(doc)
    keys: set[str] = set()
    for item in overrides:
        if "=" not in item:
            raise InputError("--set", item, "KEY=VALUE, e.g. --set components.load.mass=20",
                             "--set")
        key, _, text = item.partition("=")
        key = key.strip()
        parts = key.split(".")
        if not key or any(not part for part in parts):
            raise InputError("--set", _short(item), "a dotted KEY such as "
                             "components.cylinder.bore", "--set")
        if len(parts) > MAX_DEPTH:
            raise InputError("--set", _short(item), f"a KEY of at most {MAX_DEPTH} dotted "
                             "parts, such as components.cylinder.bore", "--set")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        except RecursionError:
            value = None
        if value is None or nesting_depth(value) > MAX_DEPTH - len(parts):
            raise InputError(key, _short(text.strip()), f"a value whose tables and arrays nest "
                             f"at most {MAX_DEPTH} deep with its key", "--set")
        node = doc
        for depth, part in enumerate(parts[:-1]):
            if part not in node:
                keys.add(".".join(parts[: depth + 1]))
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise InputError(".".join(parts[: depth + 1]), child,
                                 "a table; this key holds a value, so it has no sub-keys",
                                 "--set")
            node = child
        drop_other_size(node, {parts[-1]: value})
        node[parts[-1]] = value
        keys.add(key)
    return doc, keys


def _short(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters for a message (``...`` marks the cut)."""
    return text if len(text) <= limit else text[:limit] + "..."


def _convert(exc: ValidationError, prefix: str, model: type[BaseModel], source: str,
             set_keys: set[str]) -> InputError:
    errors = exc.errors()
    # a misspelled key is both unknown and leaves a required key missing: the unknown
    # key is the one to name
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(x) for x in err["loc"]]
    key = _dotted([prefix, *err["loc"]] if prefix else list(err["loc"]))
    value = err.get("input")
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        allowed = list(model.model_fields) if len(loc) == 1 else []
        close = difflib.get_close_matches(loc[-1], allowed, n=1) if allowed else []
        msg = "unknown key" + (f" (did you mean '{close[0]}'?)" if close else "") + (
            f"; allowed keys: {', '.join(allowed)}" if allowed else "")
    elif err["type"] == "missing":
        value = None
        msg = "required key is missing"
    elif isinstance(value, dict) and not loc:
        value = None
    return InputError(key, value, msg, source_of(key, set_keys, source))


def _dotted(loc: list[str | int]) -> str:
    """A validation error's location as a key: ``control.setpoint[0].value``."""
    key = ""
    for part in loc:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    return key


def source_of(key: str, set_keys: set[str] | frozenset[str], source: str) -> str:
    """Where the value at ``key`` came from: ``--set``, the file, or both."""
    if any(key == k or key.startswith((k + ".", k + "[")) for k in set_keys):
        return "--set"
    inside = sorted(k for k in set_keys if k.startswith((key + ".", key + "[")))
    if inside:
        return f"{source} with --set {', '.join(inside)}"
    return source


class ValidatedTables:
    """Tables of one base document already validated, for documents made from it.

    A design study validates many documents that differ from one base in a few
    keys; each is a copy of the base in which only the tables on the way to a
    changed key are copied, so every other table is the base's very object.
    Within :func:`reusing`, :func:`build_scenario` takes the validated model of
    such a table from here instead of validating it again (validated models are
    frozen, so sharing them is safe).  Only tables seen while :attr:`learning`
    is true are kept: the base's, so memory stays that of one document.  A copied
    or changed table is always validated in full.
    """

    def __init__(self) -> None:
        self.learning = True
        self._models: dict[tuple[Any, ...], tuple[Any, Any]] = {}

    def get(self, key: tuple[Any, ...], data: Any) -> Any:
        """The model validated from this very ``data`` under ``key``, or None."""
        hit = self._models.get(key)
        return hit[1] if hit is not None and hit[0] is data else None

    def put(self, key: tuple[Any, ...], data: Any, model: Any) -> None:
        """Keep ``model`` validated from ``data`` (while learning)."""
        if self.learning:
            self._models[key] = (data, model)


_REUSE: ContextVar[ValidatedTables | None] = ContextVar("pneumo_validated_tables", default=None)


@contextmanager
def reusing(tables: ValidatedTables) -> Iterator[None]:
    """Let :func:`build_scenario` reuse (and, while learning, keep) validated ``tables``."""
    token = _REUSE.set(tables)
    try:
        yield
    finally:
        _REUSE.reset(token)


def _validate(model: type[BaseModel], data: Any, prefix: str, source: str, set_keys: set[str],
              context: Mapping[str, Any], reusable: bool = True) -> Any:
    """``data`` validated as ``model``; a validation error becomes one :class:`InputError`.

    A table validated against objects in ``context`` (the components) is not
    ``reusable``: it is validated afresh for every document.
    """
    if not isinstance(data, dict):
        raise InputError(prefix, data, "a table of keys", source_of(prefix, set_keys, source))
    reuse = _REUSE.get() if reusable else None
    key = (model, id(data), tuple(sorted(context.items())))
    if reuse is not None:
        done = reuse.get(key, data)
        if done is not None:
            return done
    try:
        validated = model.model_validate(data, context=dict(context))
    except ValidationError as exc:
        raise _convert(exc, prefix, model, source, set_keys) from None
    if reuse is not None:
        reuse.put(key, data, validated)
    return validated


def build_scenario(doc: dict[str, Any], source: str, set_keys: set[str] | None = None) -> Scenario:
    """Validate a scenario document (already read and overridden) into a :class:`Scenario`."""
    set_keys = set_keys or set()
    for key in doc:
        if key not in SECTIONS:
            raise InputError(key, None, f"unknown section; allowed: {', '.join(SECTIONS)}",
                             source_of(key, set_keys, source))
    ambient = _validate(AmbientSettings, doc.get("ambient", {}), "ambient", source, set_keys, {})
    ctx = {"p_ambient": ambient.p}
    info = _validate(ScenarioInfo, doc.get("scenario", {}), "scenario", source, set_keys, ctx)
    sim = _validate(SimulationSettings, doc.get("simulation", {}), "simulation", source,
                    set_keys, ctx)
    gas = _validate(GasSettings, doc.get("gas", {}), "gas", source, set_keys, ctx)
    flow = _validate(FlowReference, doc.get("flow_reference", {}), "flow_reference", source,
                     set_keys, ctx)
    raw_components = doc.get("components")
    if not isinstance(raw_components, dict) or not raw_components:
        raise InputError("components", raw_components,
                         "a table of named components, e.g. [components.supply]", source)
    components: dict[str, Component[Any]] = {}
    for name, data in raw_components.items():
        prefix = f"components.{name}"
        where = source_of(prefix, set_keys, source)
        if not isinstance(data, dict):
            raise InputError(prefix, data, "a table with a 'type' key", where)
        kind = data.get("type")
        if not isinstance(kind, str) or kind not in COMPONENT_TYPES:
            raise InputError(f"{prefix}.type", kind,
                             f"one of {', '.join(COMPONENT_TYPES)}",
                             source_of(f"{prefix}.type", set_keys, source))
        cls = COMPONENT_TYPES[kind]
        params = _validate(cls.params_model, data, prefix, source, set_keys, ctx)
        components[name] = cls(name, params)
    circuit = _validate(CircuitSettings, doc.get("circuit", {}), "circuit", source, set_keys, ctx)
    raw_schedule = doc.get("schedule", {})
    if not isinstance(raw_schedule, dict):
        raise InputError("schedule", raw_schedule, "a table of valve schedules", source)
    schedule = {}
    for name, data in raw_schedule.items():
        if name not in components:
            raise InputError(f"schedule.{name}", None,
                             f"a schedule for an unknown component; components: "
                             f"{', '.join(components)}", source_of(f"schedule.{name}",
                                                                   set_keys, source))
        schedule[name] = _validate(Schedule, data, f"schedule.{name}", source, set_keys, ctx)
    control = None
    if "control" in doc:
        control = _validate(ControlSettings, doc["control"], "control", source, set_keys,
                            {**ctx, "components": components,
                             "scenario_dir": str(Path(source).parent)}, reusable=False)
        for name in control.commanded().values():
            if name in schedule and schedule[name].switch:
                key = f"schedule.{name}.switch"
                raise InputError(key, None, "a valve the controller commands takes only an "
                                 "initial position", source_of(key, set_keys, source))
    return Scenario(source=source, info=info, simulation=sim, gas=gas, ambient=ambient,
                    flow_reference=flow, components=components,
                    connections=circuit.connections, schedule=schedule, document=doc,
                    set_keys=frozenset(set_keys), control=control)


#: the keys that give a flow path's size, one at a time (C or a catalogue form)
SIZE_KEYS = ("C", *_FLOW_FORMS)


def drop_other_size(table: dict[str, Any], new: Mapping[str, Any]) -> None:
    """A flow table given a size in one form loses its size in the others (and their
    ``b`` and ``Cd``): a variant or ``--set`` that writes ``Qn`` replaces the base's ``C``.

    Only plain values count as sizes (a table named ``C`` is a component, not a size).
    """
    sizes = [k for k, v in new.items() if k in SIZE_KEYS and not isinstance(v, dict)]
    if not sizes or not any(k in table and not isinstance(table[k], dict)
                            for k in SIZE_KEYS if k not in sizes):
        return
    for key in (*SIZE_KEYS, "b", "Cd"):
        if key not in sizes and not isinstance(table.get(key), dict):
            table.pop(key, None)


def _merged(base: dict[str, Any], variant: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``variant`` laid over it: tables merge key by key, values replace
    (a flow path's size in a new form replaces the old one, see :func:`drop_other_size`)."""
    out = copy.deepcopy(base)
    drop_other_size(out, variant)
    for key, value in variant.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def read_with_base(path: str | Path, depth: int = 0) -> dict[str, Any]:
    """Read a scenario file; one with ``[scenario] extends = "BASE"`` is laid over its base.

    BASE is a file relative to the scenario's folder, or the name of a built-in
    scenario; a variant then states only what it changes.
    """
    doc = read_document(path)
    info = doc.get("scenario")
    if not isinstance(info, dict) or "extends" not in info:
        return doc
    base_name = info.pop("extends")
    key = "scenario.extends"
    if not isinstance(base_name, str) or not base_name:
        raise InputError(key, base_name, "a scenario file or the name of a built-in scenario",
                         str(path))
    if depth >= 5:
        raise InputError(key, base_name, "at most 5 levels of 'extends' (is there a loop?)",
                         str(path))
    # as on the command line: a name (no suffix, no folder part) is a built-in scenario
    is_file = Path(base_name).suffix != "" or "/" in base_name
    base = Path(path).parent / base_name
    if not is_file:
        from importlib import resources

        preset = resources.files("pneumo").joinpath("presets", f"{base_name}.toml")
        if not preset.is_file():
            raise InputError(key, base_name, "a scenario file (relative to this one, with its "
                             "suffix) or the name of a built-in scenario", str(path))
        base = Path(str(preset))
    elif not base.is_file():
        raise InputError(key, base_name, "a scenario file (relative to this one) or the "
                         "name of a built-in scenario", str(path))
    return _merged(read_with_base(base, depth + 1), doc)


def load_scenario(path: str | Path, overrides: Iterable[str] = (),
                  source: str | None = None) -> Scenario:
    """Read, override and validate a scenario file; errors name ``source`` (default the path)."""
    source = source or str(path)
    doc = read_with_base(path)
    doc, keys = apply_overrides(doc, overrides)
    try:
        return build_scenario(doc, source, keys)
    except InputError as exc:
        if exc.source is None:
            raise exc.with_source(source) from None
        raise
