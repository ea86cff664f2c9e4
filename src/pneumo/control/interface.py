"""What every controller sees and gives: named slots of fixed-size numeric arrays.

A controller is a step function ``step(p, s, i, o)`` over four float arrays: its
parameters ``p`` (tunables, the scenario's values at the start), its state ``s``
(kept from scan to scan, zero at the start), the inputs ``i`` of this scan and the
outputs ``o`` it writes.  Every slot has a name: the step indexes by the fields of
module-level slot tuples (``p[P.kp]``, ``s[S.integral]``, ``i[I.x]``,
``o[O.command_A]``), which are plain ints, so the step reads like the algorithm and
still compiles to a fixed array index (numba freezes a module-level named tuple of
ints into literals; the exporters resolve it to a constant).

The step uses only arithmetic, comparisons, ``abs``/``min``/``max``/``math.sqrt``/
``math.exp``, if/else and calls of helpers: functions of its own module, or blocks
declared with :func:`block` (:mod:`pneumo.control.blocks`); no loops, no Python
objects, no allocation, so that it can be translated to C and IEC 61131-3 Structured
Text line by line.  :func:`controller` declares a step's spec; :func:`step_helper` is
the one rule of what a step may call, for the compiled loop, single precision and the
exporters alike.
"""

from __future__ import annotations

import types
from collections import namedtuple
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from pneumo.units import DIMENSIONS, dimension_named

#: the inputs of one scan, each with its meaning and SI unit
INPUTS = {
    "t": "time since the start [s]",
    "dt": "scan period [s]",
    "x": "measured piston position [m]",
    "pA": "measured chamber A pressure [Pa abs]",
    "pB": "measured chamber B pressure [Pa abs]",
    "p_supply": "measured supply pressure [Pa abs]",
    "setpoint": "set-point (m, m/s or N: the controller's set-point dimension)",
    "limit_retracted": "retracted limit switch (1 closed)",
    "limit_extended": "extended limit switch (1 closed)",
}
#: the outputs of one scan
OUTPUTS = {
    "command_A": "command of the valve (or of chamber A's valve): +1, 0 or -1; of a "
                 "proportional valve, its spool command from -1 to 1; of a proportional "
                 "regulator, its set-pressure command from 0 to 1",
    "command_B": "command of chamber B's valve, for a pair: +1 charge, 0 hold, -1 exhaust; "
                 "of a proportional regulator, its set-pressure command from 0 to 1",
    "duty": "PWM duty of the command in [0, 1] (1: held all period)",
}
INPUT_NAMES = tuple(INPUTS)
OUTPUT_NAMES = tuple(OUTPUTS)
N_INPUTS = len(INPUTS)
N_OUTPUTS = len(OUTPUTS)


def slots(*names: str) -> Any:
    """A named tuple of the indices ``0, 1, ...`` of ``names``: ``slots("kp", "kd").kd == 1``.

    Declare one at module level for a controller's parameters and one for its
    states; index the arrays by its fields.
    """
    bad = [n for n in names if not n.isidentifier() or n.startswith("_")]
    if bad or len(set(names)) != len(names) or not names:
        raise ValueError("slots are distinct names that are identifiers not starting with '_'"
                         + (f" ({bad[0]!r} is not)" if bad else ""))
    return namedtuple("Slots", names)(*range(len(names)))


#: the input slots: ``i[I.x]`` is the measured position
I = slots(*INPUT_NAMES)  # noqa: E741 - the inputs array is ``i``; its slots are ``I``
#: the output slots: ``o[O.command_A]`` is the first valve's command
O = slots(*OUTPUT_NAMES)  # noqa: E741

# the same indices as plain ints, for the loop that fills the arrays
I_T, I_DT, I_X, I_PA, I_PB, I_PS, I_SP, I_LIM_RET, I_LIM_EXT = I
O_A, O_B, O_DUTY = O

Step = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
F = TypeVar("F", bound=Callable[..., Any])


def block(func: F) -> F:
    """Declare ``func`` a block that any controller's step may call (written in the step's
    subset; see :mod:`pneumo.control.blocks`); it is returned unchanged."""
    func.step_block = True  # type: ignore[attr-defined]
    return func


def step_helper(scope: Mapping[str, Any], name: str) -> types.FunctionType | None:
    """The function ``name`` means in the module namespace ``scope`` (a step's, or a
    helper's), if a step may call it: a function defined in that module, or a
    :func:`block`.  None for anything else (a built-in, a class, another module's
    function), which the compiler, single precision and the exporters leave alone or
    refuse alike."""
    obj = scope.get(name)
    if not isinstance(obj, types.FunctionType):
        return None
    if obj.__module__ == scope.get("__name__") or getattr(obj, "step_block", False):
        return obj
    return None


def with_helpers(step: Callable[..., Any], wrap: Callable[[types.FunctionType], Any],
                 replace: Mapping[str, Any] | None = None) -> types.FunctionType:
    """A copy of ``step`` whose calls of helpers (:func:`step_helper`, recursively) go
    to ``wrap`` of copies of them, each helper copied once; every copy sees the names of
    ``replace`` in place of its module's (single precision's ``math``)."""
    from pneumo._jit import rebound

    wrapped: dict[int, Any] = {}

    def copy_of(func: types.FunctionType) -> types.FunctionType:
        namespace = {**func.__globals__, **(replace or {})}
        for name in func.__code__.co_names:
            helper = step_helper(func.__globals__, name)
            if helper is None or helper is func:
                continue
            if id(helper) not in wrapped:
                wrapped[id(helper)] = wrap(copy_of(helper))
            namespace[name] = wrapped[id(helper)]
        clone: types.FunctionType = rebound(func, namespace)
        return clone

    assert isinstance(step, types.FunctionType), "a step is a plain function"
    return copy_of(step)

#: what a controller may say about its set-point and its valves
SETPOINTS = ("length", "velocity", "force", "none")
ARRANGEMENTS = ("single", "pair", "proportional", "regulators")
#: parameters the cylinder supplies when their default is None
PLANT_PARAMS = {"A_cap": "area", "A_ann": "area", "A_rod": "area", "p0": "pressure",
                "stroke": "length", "V_A0": "volume", "V_B0": "volume"}


@dataclass(frozen=True)
class ControllerSpec:
    """A controller: its step function and the names of its parameters and states.

    ``defaults`` gives every parameter's default (SI) or None when the plant supplies
    it (:data:`PLANT_PARAMS`: areas, ambient pressure, stroke, dead volumes);
    ``setpoint`` is the set-point's dimension; ``arrangement`` is ``"single"`` (one
    valve), ``"pair"`` (one per chamber), ``"proportional"`` (one proportional
    valve) or ``"regulators"`` (proportional pressure regulators); ``pwm`` says
    whether the duty output is used; ``positive`` names the parameters that must be
    > 0 (every other one is >= 0); ``dimensions`` gives every
    parameter's dimension (a key of :data:`pneumo.units.DIMENSIONS`), by which a gain
    written with a unit (``t_lag = "7 ms"``) is read into SI once, at
    load.  ``source`` is the file of a controller of one's own (None for a built-in).
    """

    name: str
    description: str
    step: Step
    params: tuple[str, ...]
    defaults: dict[str, float | None]
    states: tuple[str, ...]
    setpoint: str
    arrangement: str
    pwm: bool
    positive: tuple[str, ...] = ()
    dimensions: Mapping[str, str] = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self) -> None:
        names = set(self.params)
        if set(self.dimensions) != names or set(self.defaults) != names:
            missing = sorted(names - set(self.dimensions) or names - set(self.defaults))
            extra = sorted((set(self.dimensions) | set(self.defaults)) - names)
            raise ValueError(f"controller {self.name}: give every parameter a default and "
                             f"a dimension, and no others ("
                             + (f"missing {missing[0]!r}" if missing else
                                f"{extra[0]!r} is not a parameter") + ")")
        unknown = sorted(set(self.dimensions.values()) - set(DIMENSIONS))
        if unknown:
            raise ValueError(f"controller {self.name}: unknown dimension {unknown[0]!r}; one "
                             f"of {', '.join(DIMENSIONS)}")
        if self.setpoint not in SETPOINTS:
            raise ValueError(f"controller {self.name}: setpoint {self.setpoint!r}: one of "
                             f"{', '.join(SETPOINTS)}")
        if self.arrangement not in ARRANGEMENTS:
            raise ValueError(f"controller {self.name}: arrangement {self.arrangement!r}: one "
                             f"of {', '.join(ARRANGEMENTS)}")
        plant = [n for n, v in self.defaults.items() if v is None and n not in PLANT_PARAMS]
        if plant:
            raise ValueError(f"controller {self.name}: parameter {plant[0]!r} has no default; "
                             f"only the plant's {', '.join(PLANT_PARAMS)} may be None")
        wrong = sorted(set(self.positive) - names)
        if wrong:
            raise ValueError(f"controller {self.name}: positive names {wrong[0]!r}, which is "
                             "not a parameter")


def controller(params: Any, states: Any, *, setpoint: str,
               defaults: Mapping[str, float | str | None], dimensions: Mapping[str, str],
               arrangement: str = "single", pwm: bool = False, positive: tuple[str, ...] = (),
               name: str | None = None, description: str = "") -> Callable[[Step], Step]:
    """Declare a step function a controller: a decorator that attaches its spec.

    Parameters
    ----------
    params, states : named tuple of slots
        The parameter and state slots (:func:`slots`), in array order.
    setpoint : str
        The set-point's dimension: ``"length"``, ``"velocity"``, ``"force"`` or
        ``"none"``.
    defaults : mapping
        Every parameter's default: an SI number, a string with a unit (``"7 ms"``),
        or None for a plant parameter (:data:`PLANT_PARAMS`).
    dimensions : mapping
        Every parameter's dimension: a key of :data:`pneumo.units.DIMENSIONS`
        (``"length"``, ``"per_length"``), or its SI unit (``"1/m"``, ``"s/m"``).
    arrangement : str
        ``"single"`` (one valve, ``command_A``), ``"pair"`` (one per chamber) or
        ``"proportional"`` (one proportional valve: ``command_A`` is its spool command,
        continuous from -1 to 1) or ``"regulators"`` (a proportional pressure regulator
        feeding chamber A and optionally one feeding B: ``command_A``, ``command_B`` are
        their set-pressure commands from 0 to 1, the 0 to 10 V input as ``U/10 V``).
    pwm : bool
        Whether ``duty`` is used: the command is held ``duty * pwm_period``.
    positive : tuple of str
        The parameters that must be > 0 (the others >= 0).
    name : str, optional
        The controller's name (default: the function's, without ``_step``).
    description : str
        One line for listings (default: the first line of the docstring).

    Returns
    -------
    callable
        The decorator; the step itself is returned unchanged, with the spec as
        ``step.controller_spec``.
    """
    from pneumo.params.quantities import to_si

    def declare(step: Step) -> Step:
        label = name or step.__name__.removesuffix("_step")
        for kind, tup in (("params", params), ("states", states)):
            if not (isinstance(tup, tuple) and hasattr(tup, "_fields")
                    and list(tup) == list(range(len(tup)))):
                raise ValueError(f"controller {label}: {kind} must be slots(...) of the "
                                 "names in array order")
        # a dimension by its name ("length") or by its SI unit ("1/m", "N/m")
        dims = {key: dimension_named(dim) or dim for key, dim in dimensions.items()}
        si: dict[str, float | None] = {}
        for key, value in defaults.items():
            if value is None or key not in dims:  # the spec says what is wrong with it
                si[key] = None
                continue
            try:
                si[key] = to_si(value, dims[key])
            except ValueError as exc:
                raise ValueError(f"controller {label}: default {key} = {value!r}: {exc}"
                                 ) from None
        doc = (step.__doc__ or "").strip().splitlines()
        spec = ControllerSpec(label, description or (doc[0] if doc else label), step,
                              tuple(params._fields), si, tuple(states._fields), setpoint,
                              arrangement, pwm, tuple(positive), dims)
        step.controller_spec = spec  # type: ignore[attr-defined]
        return step

    return declare


def spec_of(step: Callable[..., Any]) -> ControllerSpec | None:
    """The spec :func:`controller` attached to ``step`` (None for an undeclared function)."""
    spec = getattr(step, "controller_spec", None)
    return spec if isinstance(spec, ControllerSpec) else None
