"""Everything the hydraulics and mechanics need from geometry, built once per pump.

:func:`build_geometry` runs the rack-cutter profile, the mesh tables over (phi, I), the housing
bores and the lateral and drain factors, and returns a :class:`Geometry` Module (a pytree, so a
gradient with respect to any pump parameter flows through it).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..pump import involute
from ..pump.model import Pump, with_bore_profile
from . import chambers, gaps, kinematics
from .tables import GeometryTables, build_tables

Array = jax.Array


class Geometry(eqx.Module):
    """Geometry of one pump, in SI.

    Attributes:
        tables: the mesh tables (volumes, openings, throats, pressure surfaces) over (phi, I).
        setup: the tooth profile and half outlines the tables were built from.
        bores: the housing bores of gear 1 and gear 2.
        lateral: lateral-gap sums over one tooth face.
        drain: width over length of each chamber's drain rectangle (Eq. 86).
        displacement: per revolution, from the tables (m^3): the classical trapped-pair value
            (matches the closed form 2 pi b (r_a^2 - r_w^2 - p_b^2/12)).
        sealed_displacement: the thesis's Eq. 102, each tooth space on its own (m^3); the
            theoretical flow of the hydraulics (see :func:`kinematics.sealed_displacement`).
        r_a, r_root, r_base: tip, root and base radii.
        tip_half_angle: half the tip land's angle.
    """

    tables: GeometryTables
    setup: chambers.MeshSetup
    bores: tuple
    lateral: gaps.LateralFactors
    drain: Array
    displacement: Array
    sealed_displacement: Array
    r_a: Array
    r_root: Array
    r_base: Array
    tip_half_angle: Array

    @property
    def teeth(self) -> int:
        return self.tables.teeth

    def working_pressure_angle(self, gears, centre_distance=None):
        cd = gears.centre_distance if centre_distance is None else centre_distance
        return involute.working_pressure_angle(cd, gears.module, gears.teeth, gears.pressure_angle)


def build_geometry(pump: Pump, window: tuple[int, ...] | None = None) -> Geometry:
    """Profile, tables, bores and gap factors of a pump (its time, dominated by the mesh
    tables, is measured by ``benchmarks/geometry.py``).

    ``window``: as in :func:`~gpjax_pump.geometry.tables.build_tables`; needed (from
    :func:`~gpjax_pump.geometry.tables.envelope_window`) where ``pump``'s tooth or groove
    dimensions are traced, e.g. for a design gradient.
    """
    setup = chambers.mesh_setup(pump)
    # The mesh tables do not see the bore: built from the pump without its profile, pumps that
    # differ only in their bore (any table length) share one compiled build.
    tables = build_tables(
        with_bore_profile(pump, None, pump.housing.bore_profile_file), setup, window
    )
    profile = setup.profile
    lateral = gaps.lateral_factors(setup.ccw.points, profile.fillet_start_left)
    drain = gaps.drain_factor(
        profile.r_root,
        pump.lateral_gap.drain_inner_radius,
        pump.gears.teeth,
        pump.lateral_gap.drain_width_factor,
    )
    return Geometry(
        tables=tables,
        setup=setup,
        bores=gaps.bores(pump, profile.r_a),
        lateral=lateral,
        drain=drain,
        displacement=kinematics.displacement(tables),
        sealed_displacement=kinematics.sealed_displacement(tables),
        r_a=profile.r_a,
        r_root=profile.r_root,
        r_base=profile.r_base,
        tip_half_angle=profile.tip_half_angle,
    )


def closed_form_displacement(pump: Pump):
    return chambers.displacement_closed_form(pump)


__all__ = ["Geometry", "build_geometry", "closed_form_displacement", "jnp"]
