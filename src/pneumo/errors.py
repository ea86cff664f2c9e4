"""Error types that carry what a user needs to fix the problem.

Input errors become one line on the command line (exit code 2, no traceback);
solver errors say at what time and in which state the integration failed.
"""

from __future__ import annotations


class PneumoError(Exception):
    """Base class of every error pneumo raises on purpose."""


class InputError(PneumoError, ValueError):
    """Bad user input: names the file, the key, the value and what is allowed.

    Parameters
    ----------
    key : str
        Dotted path of the offending entry, e.g. ``component.cyl.bore``.
    value : object
        The value as the user wrote it.
    allowed : str
        What would have been accepted, e.g. ``"a length > 0, such as '80 mm'"``.
    source : str, optional
        File (or ``--set``) the value came from.
    """

    def __init__(self, key: str, value: object, allowed: str, source: str | None = None):
        self.key = key
        self.value = value
        self.allowed = allowed
        self.source = source
        super().__init__(self._message())

    def _message(self) -> str:
        where = f"{self.source}: " if self.source else ""
        if not self.key:
            return f"{where}{self.allowed}"
        if self.value is None:
            return f"{where}{self.key}: {self.allowed}"
        return f"{where}{self.key} = {self.value!r}: {self.allowed}"

    def with_source(self, source: str) -> InputError:
        """Return the same error attributed to ``source`` (a file name or ``--set``)."""
        return InputError(self.key, self.value, self.allowed, source)

    def under(self, prefix: str) -> InputError:
        """Return the same error with ``prefix`` prepended to its key."""
        key = f"{prefix}.{self.key}" if self.key else prefix
        return InputError(key, self.value, self.allowed, self.source)


class CircuitError(InputError):
    """A circuit whose connections are wrong (unconnected port, port used twice, ...)."""


class SolverError(PneumoError, RuntimeError):
    """The integration could not continue; says when and in which state."""

    def __init__(self, message: str, t: float, state: dict[str, float] | None = None):
        self.t = t
        self.state = dict(state or {})
        detail = ", ".join(f"{k}={v:.6g}" for k, v in self.state.items())
        text = f"solver failed at t = {t:.9g} s: {message}"
        if detail:
            text += f" (state: {detail})"
        super().__init__(text)
