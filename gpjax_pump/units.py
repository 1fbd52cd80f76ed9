"""Unit conversions between the engineering units at the edges and SI inside the library.

Everything inside :mod:`gpjax_pump` is SI: m, Pa (gauge unless named ``_abs``), m^3/s, N, N*m,
rad, s, K. Engineering units appear only in pump files, CSV columns, CLI options, JSON keys and
plots, always written into the name (``_mm``, ``_bar``, ``_lpm``, ``_rpm``, ``_degC``, ...); the
one table of those suffixes and their SI scales is :data:`gpjax_pump.edges.units.UNITS`, built
on the constants here.

Pressures are gauge throughout, referred to the atmosphere ``P_ATM``, as in the thesis (Eq. 2-3).
The fluid model converts to absolute pressure where the entrained air needs it.
"""

import math

P_ATM = 101_325.0  # Pa, standard atmosphere: the reference of every gauge pressure here
KELVIN = 273.15

MM = 1e-3
UM = 1e-6
BAR = 1e5
CC = 1e-6  # cm^3 in m^3
LPM = 1e-3 / 60.0  # L/min in m^3/s
RPM = 2.0 * math.pi / 60.0  # rev/min in rad/s
DEG = math.pi / 180.0
CST = 1e-6  # centistokes in m^2/s
GPA = 1e9


def degc_to_kelvin(t_c):
    return t_c + KELVIN


def kelvin_to_degc(t_k):
    return t_k - KELVIN
