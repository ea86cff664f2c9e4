"""Discrete-time control: controllers that run at a fixed scan period, as a PLC or an
Arduino runs them, on the simulated plant.

A scenario with a ``[control]`` table is run sample by sample: at every sample
instant the sensors are read (with their resolution, noise and delay), the
controller's step function computes the valve commands, and the plant is
integrated to the next sample with those commands held (zero-order hold).
"""
