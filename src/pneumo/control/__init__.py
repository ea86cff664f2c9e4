"""Discrete-time control: controllers that run at a fixed scan period, as a PLC or an
Arduino runs them, on the simulated plant.

A scenario with a ``[control]`` table is run sample by sample: at every sample
instant the sensors are read (with their resolution, noise and delay), the
controller's step function computes the valve commands, and the plant is
integrated to the next sample with those commands held (zero-order hold).

A controller of one's own is a step function declared with :func:`controller` over
named slots (:func:`slots`, the inputs :data:`I` and outputs :data:`O`), in a file
the scenario names as ``controller = "FILE.py:FUNCTION"`` (docs/control.md).
"""

from pneumo.control.interface import I, O, controller, slots

__all__ = ["I", "O", "controller", "slots"]
