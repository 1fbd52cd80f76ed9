"""What the built geometry of a pump gives, next to the closed forms of identical involute gears.

:func:`geometry_report` reads the displacement and the kinematic flow irregularity off the tables
and sets them beside V = 2 pi b (r_a^2 - r_w^2 - p_b^2/12) and its irregularity
(:mod:`gpjax_pump.pump.involute`), with the gear radii, the working pressure angle, contact ratio
and backlash, and the extreme chamber volumes: the numbers of ``gpjax-pump geometry``, for any
caller that holds a :class:`~gpjax_pump.geometry.build.Geometry`.
"""

from __future__ import annotations

import numpy as np

from .. import units as u
from ..pump import involute as inv
from . import kinematics

__all__ = ["geometry_report"]


def geometry_report(pump, geometry, build_seconds: float | None = None) -> dict:
    """The geometry of ``pump`` as a JSON-able dict (engineering units in the key names).

    From the tables: the displacement (z times the trapped pair's swing, see
    :mod:`gpjax_pump.geometry.kinematics`), the kinematic flow irregularity and the reference
    chamber's extreme volumes, at the nominal centre distance. Closed forms from
    :mod:`gpjax_pump.pump.involute`. ``build_seconds`` is passed through as the time it took to
    obtain ``geometry`` (None when not measured).
    """
    g = pump.gears
    z = g.teeth
    m, alpha, x, cd, width = g.module, g.pressure_angle, g.profile_shift, g.centre_distance, g.width
    t = geometry.tables
    r_a = float(geometry.r_a)
    displacement = float(geometry.displacement)
    closed = float(inv.displacement_closed_form(cd, m, z, alpha, r_a, width))
    v1 = np.asarray(t.column("volume_1"))
    pair, _ = kinematics.pair_volume(t)
    profile = geometry.setup.profile
    return {
        "name": pump.name,
        "teeth": z,
        "module_mm": float(m) / u.MM,
        "pressure_angle_deg": float(alpha) / u.DEG,
        "profile_shift": float(x),
        "width_mm": float(width) / u.MM,
        "centre_distance_mm": float(cd) / u.MM,
        "displacement_cc": displacement / u.CC,
        "displacement_closed_form_cc": closed / u.CC,
        "displacement_deviation_pct": 100.0 * (displacement / closed - 1.0),
        # Eq. 102 taken literally (each tooth space on its own): the theoretical flow of
        # `simulate` (see gpjax_pump.geometry.kinematics.sealed_displacement).
        "displacement_eq102_cc": float(geometry.sealed_displacement) / u.CC,
        "flow_irregularity": float(kinematics.flow_irregularity(t)),
        "flow_irregularity_closed_form": float(
            inv.flow_irregularity_closed_form(cd, m, z, alpha, r_a)
        ),
        "tip_radius_mm": r_a / u.MM,
        "root_radius_mm": float(geometry.r_root) / u.MM,
        "base_radius_mm": float(geometry.r_base) / u.MM,
        "form_radius_mm": float(profile.r_form) / u.MM,
        "working_pitch_radius_mm": 0.5 * float(cd) / u.MM,
        "working_pressure_angle_deg": float(geometry.working_pressure_angle(g)) / u.DEG,
        "contact_ratio": float(inv.contact_ratio(cd, m, z, alpha, r_a)),
        "backlash_mm": float(inv.circumferential_backlash(cd, m, z, alpha, x)) / u.MM,
        "normal_backlash_mm": float(inv.normal_backlash(cd, m, z, alpha, x)) / u.MM,
        "tip_land_mm": 2.0 * r_a * float(geometry.tip_half_angle) / u.MM,
        "undercut": bool(profile.undercut),
        "chamber_volume_max_mm3": float(v1.max()) / u.MM**3,
        "chamber_volume_min_mm3": float(v1.min()) / u.MM**3,
        "pair_volume_min_mm3": float(np.min(np.asarray(pair))) / u.MM**3,
        "table_points": t.points,
        "centre_distance_nodes": len(t.offsets),
        "build_seconds": build_seconds,
    }
