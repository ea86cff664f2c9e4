"""Force control with proportional pressure regulators: the chamber pressures set, not
metered.

A proportional pressure regulator (``regulator`` of mode ``proportional``) holds its
outlet at a set pressure that follows a 0 to 10 V command; one per chamber makes the
seed's "control both chamber pressures" a matter of two set points.  The controller
turns the force wanted into chamber A's pressure with the force balance (seed Eq. 5),

    pA* = (F* + pB A_ann + p0 A_rod) / A_cap,

from the measured ``pB``, with ``F* = F_set + kp e_F + I``, ``e_F = F_set - F_p`` the
error of the measured pressure force, ``dI/dt = ki e_F`` clamped to ``i_max``; chamber
B's regulator holds ``pB_gauge`` above the ambient, or, for a falling force, what the
force wanted needs against chamber A as it is,

    pB* = max(p0 + pB_gauge, (pA A_cap - p0 A_rod - F*) / A_ann)

since charging B is fast where venting A through the regulator's relief is slow.  A
regulator's command is ``(p* - p0)/full_gauge`` (``full_gauge`` its set pressure at
10 V above the ambient), clipped to 0..1.
"""

from __future__ import annotations

import numpy as np

from pneumo.control.interface import PLANT_PARAMS, I, O, controller, slots

#: the plant's figures the step reads, which the cylinder supplies
_PLANT_NAMES = ("A_cap", "A_ann", "A_rod", "p0")

REGULATED_P = slots("kp", "ki", "i_max", "pB_gauge", "full_gauge", "A_cap", "A_ann", "A_rod",
                    "p0")
REGULATED_S = slots("integral",)


@controller(
    REGULATED_P, REGULATED_S, setpoint="force", arrangement="regulators",
    defaults={"kp": 0.0, "ki": 20.0, "i_max": 500.0, "pB_gauge": "1 bar",
              "full_gauge": "6 bar", **dict.fromkeys(_PLANT_NAMES)},
    dimensions={"kp": "count", "ki": "frequency", "i_max": "force",
                "pB_gauge": "pressure_difference", "full_gauge": "pressure_difference",
                **{name: PLANT_PARAMS[name] for name in _PLANT_NAMES}},
    positive=("full_gauge",),
    description="force control by two proportional pressure regulators: chamber A's "
                "pressure from the force balance, B's held")
def force_regulated_step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
    """Force control with a proportional pressure regulator per chamber (see the module).

    State: the integral of the force error [N].
    """
    p0 = p[REGULATED_P.p0]
    a_cap, a_ann, a_rod = p[REGULATED_P.A_cap], p[REGULATED_P.A_ann], p[REGULATED_P.A_rod]
    f_set = i[I.setpoint]
    f_p = i[I.pA] * a_cap - i[I.pB] * a_ann - p0 * a_rod
    e = f_set - f_p
    i_max = p[REGULATED_P.i_max]
    s[REGULATED_S.integral] = min(i_max, max(-i_max, s[REGULATED_S.integral]
                                             + p[REGULATED_P.ki] * e * i[I.dt]))
    f_cmd = f_set + p[REGULATED_P.kp] * e + s[REGULATED_S.integral]
    p_a = (f_cmd + i[I.pB] * a_ann + p0 * a_rod) / a_cap
    # a falling force: chamber B also pushes back, charged to what the force wanted
    # needs against chamber A as it is (A vents slowly through the regulator's relief)
    p_b = max(p0 + p[REGULATED_P.pB_gauge], (i[I.pA] * a_cap - p0 * a_rod - f_cmd) / a_ann)
    span = p[REGULATED_P.full_gauge]
    o[O.command_A] = min(1.0, max(0.0, (p_a - p0) / span))
    o[O.command_B] = min(1.0, max(0.0, (p_b - p0) / span))
    o[O.duty] = 1.0


#: the controllers with proportional regulators, for the built-ins' table
REGULATED_STEPS = (force_regulated_step,)
