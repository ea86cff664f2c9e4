"""Reference constants of the standards pneumo's physics refers to."""

from __future__ import annotations

#: Specific gas constant of dry air [J/(kg K)].
R_AIR = 287.05
#: Ratio of specific heats cp/cv of air [-].
GAMMA_AIR = 1.4
#: ISO 8778 standard reference atmosphere: temperature [K].
T_ANR = 293.15
#: ISO 8778 standard reference atmosphere: density [kg/m^3].
RHO_ANR = 1.185
#: ISO 8778 standard reference atmosphere: pressure [Pa].
P_ANR = 1.0e5
#: Default start of the laminar region of ISO 6358 flow (pressure ratio) [-].
B_LAMINAR = 0.999
#: Standard gravity [m/s^2].
G_N = 9.80665
