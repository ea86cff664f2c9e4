"""Which code a request to ``pneumo serve`` may make the server run: none of its own.

A scenario's ``[control] controller`` may name a Python file (``FILE.py:FUNCTION``)
that is imported and executed.  On the command line that is the user's own
file; on the server it would be a file the *request* names, run with the
server's rights.  So a request chooses among

* the built-in controllers, by name, and
* for a scenario the server offers, exactly the controller that scenario's own
  file names, when that file lies inside the ``--examples`` folder the scenario
  came from (decided once, when the server starts: :func:`own_controller`).

Any other ``control.controller`` is refused (:class:`ForeignCodeError`, answered
403) before anything is imported, with a message that echoes nothing of the
request or of the file system: the same words whether the file exists or not.
The check is made on the scenario document as the overrides leave it, just
before it is validated (:func:`load_admitted`), so no spelling of an override
(``control.controller=...``, ``control={controller=...}``) goes round it.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pneumo.errors import InputError

#: the key a refusal names
KEY = "control.controller"


class ForeignCodeError(Exception):
    """A request named a controller the server does not offer (answered 403)."""

    status = 403
    key = KEY


def _builtin_names() -> tuple[str, ...]:
    from pneumo.control.controllers import CONTROLLERS

    return tuple(CONTROLLERS)


def refusal_message() -> str:
    """The one refusal of a foreign controller: the same words for every value."""
    return (f"{KEY}: this server runs only its built-in controllers ("
            + ", ".join(_builtin_names()) + ") and, for a scenario with a controller of its "
            "own, that one; run a controller of your own with 'pneumo run' on your computer")


def chosen_controller(document: dict[str, Any]) -> Any:
    """The ``[control] controller`` of a scenario document (None when it has none)."""
    control = document.get("control")
    return control.get("controller") if isinstance(control, dict) else None


def admit(document: dict[str, Any], own: str | None) -> None:
    """Refuse a document whose controller is neither a built-in nor ``own``.

    Parameters
    ----------
    document : dict
        The scenario document with the request's overrides applied.
    own : str or None
        The ``control.controller`` the scenario's own file writes, when it names
        a file the server offers (see :func:`own_controller`); None: built-ins only.

    Raises
    ------
    ForeignCodeError
        The controller is any other string.  A value that is not a string is left
        to the validation, which refuses it without importing anything.

    Examples
    --------
    >>> admit({"control": {"controller": "position_pid"}}, None)
    >>> admit({"control": {"controller": "mine.py:step"}}, "mine.py:step")
    >>> admit({"control": {"controller": "/a/b.py:f"}}, "mine.py:step")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    pneumo.teaching.admission.ForeignCodeError: control.controller: this server runs ...
    """
    value = chosen_controller(document)
    if not isinstance(value, str) or value in _builtin_names() or (own is not None
                                                                   and value == own):
        return
    raise ForeignCodeError(refusal_message())


def own_controller(document: dict[str, Any], scenario: Path,
                   roots: Iterable[Path]) -> tuple[bool, str | None]:
    """Whether a scenario may be offered, and the controller file of its own it names.

    Parameters
    ----------
    document : dict
        The scenario file's document (its ``extends`` already laid under it).
    scenario : Path
        The scenario file; a relative controller file is relative to its folder.
    roots : iterable of Path
        The folders the server offers (the ``--examples`` folder it was found in).

    Returns
    -------
    (bool, str or None)
        ``(True, None)`` for a scenario with no controller file (a built-in or
        none); ``(True, reference)`` when its controller file lies inside one of
        ``roots``; ``(False, None)`` when it lies outside (through ``..``, an
        absolute path or a link): that scenario is not offered.
    """
    from pneumo.control.registry import is_reference

    value = chosen_controller(document)
    if not isinstance(value, str) or not is_reference(value):
        return True, None
    file = Path(value.rsplit(":", 1)[0])
    path = (file if file.is_absolute() else scenario.parent / file).resolve()
    for root in roots:
        if path.is_relative_to(root.resolve()) and path.is_file():
            return True, value
    return False, None


def load_admitted(target: str, overrides: Iterable[str], own: str | None) -> Any:
    """:func:`pneumo.load` of ``target`` with ``overrides``, refusing a foreign controller
    before the scenario is validated (validation imports a controller file)."""
    from pneumo.io.scenario import apply_overrides, build_scenario, read_with_base
    from pneumo.simulation import Simulation, resolve

    document, keys = apply_overrides(read_with_base(resolve(target)), overrides)
    admit(document, own)
    try:
        scenario = build_scenario(document, target, keys)
    except InputError as exc:
        if exc.source is None:
            raise exc.with_source(target) from None
        raise
    return Simulation(scenario)
