"""A position controller of one's own for pneumo: a PD law asks for a force, a bang-bang
valve makes it from the measured chamber pressures (docs/control.md, "Your own
controller").

The scenario names it as ``[control] controller = "pd_force.py:pd_force_step"``.  The
force wanted is ``F* = kp e - kd v`` (position error ``e``, measured speed ``v``),
at most ``f_max`` either way; the pneumatic force measured is ``F = pA A_cap - pB
A_ann - p0 A_rod``, the areas and the ambient pressure the cylinder's (their
defaults are None).  The 5/3 closed-centre valve extends while ``F* - F > f_band``,
retracts while ``F* - F < -f_band`` and holds in between.  Inside ``tol`` and slower
than ``v_stop`` it stays closed until the error exceeds twice ``tol``.

Run this file to run the scenario beside it: ``python pd_force.py``.
"""

from __future__ import annotations

import numpy as np

from pneumo.control import I, O, controller, slots

#: the parameters, in array order: p[P.kp] is the position gain
P = slots("kp", "kd", "f_max", "f_band", "tol", "v_stop", "tau", "A_cap", "A_ann", "A_rod",
          "p0")
#: the states, all zero at the start
S = slots("x_prev", "v", "init", "locked")


def speed_estimate(s: np.ndarray, x: float, dt: float, tau: float) -> float:
    """The measured position's filtered difference [m/s] (states x_prev, v, init)."""
    if s[S.init] == 0.0:
        s[S.init] = 1.0
        s[S.x_prev] = x
        return 0.0
    s[S.v] = s[S.v] + dt / (tau + dt) * ((x - s[S.x_prev]) / dt - s[S.v])
    s[S.x_prev] = x
    return s[S.v]


@controller(P, S, setpoint="length",
            defaults={"kp": "20 N/mm", "kd": "600 N s/m", "f_max": "2000 N", "f_band": "10 N",
                      "tol": "0.05 mm", "v_stop": "2 mm/s", "tau": "3 ms", "A_cap": None,
                      "A_ann": None, "A_rod": None, "p0": None},
            dimensions={"kp": "stiffness", "kd": "viscous", "f_max": "force",
                        "f_band": "force", "tol": "length", "v_stop": "velocity",
                        "tau": "time", "A_cap": "area", "A_ann": "area", "A_rod": "area",
                        "p0": "pressure"},
            positive=("kp", "tau", "f_band"))
def pd_force_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """PD position control through the measured pressure force, with an in-position lock."""
    e = i[I.setpoint] - i[I.x]
    v = speed_estimate(s, i[I.x], i[I.dt], p[P.tau])
    f_want = min(p[P.f_max], max(-p[P.f_max], p[P.kp] * e - p[P.kd] * v))
    f_meas = i[I.pA] * p[P.A_cap] - i[I.pB] * p[P.A_ann] - p[P.p0] * p[P.A_rod]
    if abs(e) <= p[P.tol] and abs(v) < p[P.v_stop]:
        s[S.locked] = 1.0
    elif abs(e) > 2.0 * p[P.tol]:
        s[S.locked] = 0.0
    command = 0.0
    if s[S.locked] == 0.0:
        if f_want - f_meas > p[P.f_band]:
            command = 1.0
        elif f_want - f_meas < -p[P.f_band]:
            command = -1.0
    o[O.command_A] = command
    o[O.command_B] = 0.0
    o[O.duty] = 1.0


if __name__ == "__main__":
    from pathlib import Path

    import pneumo

    result = pneumo.load(Path(__file__).with_suffix(".toml")).run()
    metrics = result.metrics()
    print(f"final position {metrics['x_final'] * 1e3:.2f} mm (set-point 300 mm)")
