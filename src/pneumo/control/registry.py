"""Finding a scenario's controller: a built-in by name, or one's own as ``FILE.py:FUNCTION``.

``[control] controller = "my_pd.py:pd_step"`` names the function ``pd_step`` of the
file ``my_pd.py`` beside the scenario (a path relative to the scenario's folder, or
absolute).  The function must be declared with
:func:`pneumo.control.interface.controller` and written in the export subset; both
are checked when the scenario is loaded, so that a controller that would not export,
compile or run is refused in one line naming the file, the function, the line and
what is not allowed.  The scenario's validated ``controller`` is the absolute
reference, by which :func:`find_controller` finds the spec again.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

from pneumo.control.controllers import CONTROLLERS
from pneumo.control.interface import N_INPUTS, N_OUTPUTS, ControllerSpec, spec_of

#: loaded controllers of one's own, by absolute reference, with the file's mtime
_LOADED: dict[str, tuple[int, ControllerSpec]] = {}

_REFERENCE = re.compile(r"^(?P<file>.+\.py):(?P<function>[A-Za-z_][A-Za-z0-9_]*)$")


class ControllerNotFoundError(ValueError):
    """A controller name or ``FILE.py:FUNCTION`` reference that gives no usable controller;
    the message says what is wrong and what is allowed, in one line."""


def is_reference(name: str) -> bool:
    """Whether ``name`` refers to a controller of one's own (``FILE.py:FUNCTION``)."""
    return ".py:" in name


def resolve(name: str, folder: str | Path | None) -> str:
    """``name`` checked: a built-in's name, or ``FILE.py:FUNCTION`` made absolute against
    ``folder`` (the scenario's; the current folder when None) and loaded."""
    if not is_reference(name):
        if name not in CONTROLLERS:
            raise ControllerNotFoundError("one of " + ", ".join(CONTROLLERS) + ", or a controller "
                                     "of your own as 'FILE.py:FUNCTION' (docs/control.md)")
        return name
    match = _REFERENCE.match(name)
    if match is None:
        raise ControllerNotFoundError("a controller of your own as 'FILE.py:FUNCTION', the file "
                                 "relative to the scenario's folder")
    path = Path(match["file"])
    if not path.is_absolute():
        path = Path(folder or ".") / path
    reference = f"{path.resolve()}:{match['function']}"
    find_controller(reference)
    return reference


def find_controller(name: str) -> ControllerSpec:
    """The spec of a built-in (by name) or of a resolved reference (``/abs/FILE.py:FUNC``).

    A file is imported once and again when it changes.
    """
    if not is_reference(name):
        try:
            return CONTROLLERS[name]
        except KeyError:
            raise ControllerNotFoundError("one of " + ", ".join(CONTROLLERS)) from None
    file, function = name.rsplit(":", 1)
    path = Path(file)
    try:
        mtime = path.stat().st_mtime_ns
    except OSError:
        raise ControllerNotFoundError(f"no such file {path} (a path relative to the scenario's "
                                 "folder)") from None
    cached = _LOADED.get(name)
    if cached is not None and cached[0] == mtime:
        return cached[1]
    spec = _load(path, function)
    _LOADED[name] = (mtime, spec)
    return spec


def _load(path: Path, function: str) -> ControllerSpec:
    """Import ``path``, take its ``function``'s spec and check its step against the subset."""
    from pneumo.control.flatten import ExportError, check_slots, flatten

    module_name = "pneumo_user_" + re.sub(r"\W", "_", str(path.with_suffix("")))
    module_spec = importlib.util.spec_from_file_location(module_name, path)
    if module_spec is None or module_spec.loader is None:
        raise ControllerNotFoundError(f"{path} cannot be imported as Python")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[module_name] = module  # the compiled loop and pickling find it by name
    try:
        module_spec.loader.exec_module(module)
    except SyntaxError as exc:
        del sys.modules[module_name]
        raise ControllerNotFoundError(f"{path}:{exc.lineno}: not valid Python: {exc.msg}") from None
    except Exception as exc:  # the user's module: any error it raises is reported, in one line
        del sys.modules[module_name]
        line = _line_in(exc, path)
        raise ControllerNotFoundError(f"{path}{line}: importing it failed: "
                                 f"{type(exc).__name__}: {exc}") from None
    step = getattr(module, function, None)
    if step is None or not callable(step):
        found = sorted(n for n, v in vars(module).items()
                       if spec_of(v) is not None and not n.startswith("_"))
        raise ControllerNotFoundError(f"{path} has no function '{function}'; its controllers: "
                                 + (", ".join(found) or "none (declare one with "
                                    "@controller(...))"))
    spec = spec_of(step)
    if spec is None:
        raise ControllerNotFoundError(f"{path}: '{function}' is not declared as a controller: "
                                 "decorate it with @controller(P, S, setpoint=..., "
                                 "defaults=..., dimensions=...) from pneumo.control "
                                 "(docs/control.md)")
    try:
        check_slots(flatten(spec.step), {"p": len(spec.params), "s": len(spec.states),
                                         "i": N_INPUTS, "o": N_OUTPUTS},
                    function, str(path))
    except ExportError as exc:
        raise ControllerNotFoundError(f"{exc} (docs/control.md: the step's subset)") from None
    return ControllerSpec(**{**spec.__dict__, "source": str(path)})


def _line_in(exc: BaseException, path: Path) -> str:
    """``:LINE`` of the deepest frame of ``exc`` in ``path`` (empty if none)."""
    line = ""
    tb = exc.__traceback__
    while tb is not None:
        if Path(tb.tb_frame.f_code.co_filename) == path:
            line = f":{tb.tb_lineno}"
        tb = tb.tb_next
    return line
