"""The sensors' noise: one Gaussian generator that Python and compiled code run alike.

The control loop runs in two ways, in Python scan by scan (the reference) and
compiled whole (:mod:`pneumo.control.compiled`), and both must read the same
noisy sensors at every scan.  NumPy's generators cannot run inside compiled code,
so the noise comes from this small generator, written in the subset both run:

- uniform numbers from Marsaglia's xorshift64 (Marsaglia, "Xorshift RNGs", J.
  Stat. Software 8(14), 2003; shifts 13, 7, 17, full period 2^64 - 1), its top 53
  bits as a double in (0, 1);
- normal numbers by the Box-Muller transform (Box and Muller, Ann. Math. Stat.
  29, 1958): ``z = sqrt(-2 ln u1) cos(2 pi u2)``.

Only shifts and exclusive ors touch the 64-bit state (no multiplication that
could overflow a NumPy scalar), and the floating-point part is IEEE arithmetic
and the C library's ``log`` and ``cos``, the same in both paths.  The state is a
one-element ``uint64`` array.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo._jit import jitable

#: 2^-53: a 53-bit integer times this is a double in [0, 1)
_TWO_POW_M53 = 1.1102230246251565e-16
#: mixed into the seed, so that seed 0 (an invalid xorshift state) works and nearby
#: seeds start far apart (the golden ratio's 64-bit fraction)
_SEED_MIX = 0x9E3779B97F4A7C15


def new_state(seed: int) -> np.ndarray:
    """The generator's state for ``seed`` (0 to 2^64 - 1), warmed up."""
    value = (seed ^ _SEED_MIX) & 0xFFFFFFFFFFFFFFFF
    state = np.array([value or _SEED_MIX], dtype=np.uint64)
    for _ in range(16):
        next_uniform(state)
    return state


@jitable
def next_uniform(state: np.ndarray) -> float:
    """The next uniform number in (0, 1) [-]; advances ``state``."""
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return (float(x >> np.uint64(11)) + 0.5) * _TWO_POW_M53


@jitable
def next_gaussian(state: np.ndarray) -> float:
    """The next standard normal number [-] (Box-Muller from two uniforms)."""
    u1 = next_uniform(state)
    u2 = next_uniform(state)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
