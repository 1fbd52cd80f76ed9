"""The chamber pressure equations (thesis §2.1, §2.7, Eq. 1 and 93-99), with every flow of §2.3-2.6.

State: the gauge pressures of the 2z + 2 control volumes, ordered
``[p_1,1 .. p_1,z, p_2,1 .. p_2,z, p_S, p_D]``, in bar inside the solvers (a scaling that keeps the
Newton systems well conditioned; Pa everywhere else). The independent variable is the shaft
angle phi, so one tooth pitch is always 2 pi / z whatever the speed. Which volumes each
connection joins, and the layout of the flow arrays, is :mod:`.topology`.

Every connection is a *mass* flow (kg/s). For a chamber of volume V at pressure p,
    dp/dt = K(p) / (rho(p) V) * (sum of mass inflows - rho(p) dV/dt),
which is Eq. 1 with Q referred to 0 bar gauge (Q = m / rho(0)); with mass flows the system is
exactly conservative, which the tests check. Fluid properties of a connection are taken at the
mean pressure of its two ends (thesis Eq. 69, 75).

Sign conventions (as the thesis): a flow named "from a to b" is positive from a to b; chamber
i + 1 trails chamber i (it reaches the same place one pitch later); V_2,i is the chamber of gear 2
across the contact throat from V_1,i, and V_2,i-1 the one across the flank gap.

The thesis's Eq. 98 lists the suction terms for the delivery volume and Q_SD for the last term;
the delivery volume collects Q_{j,i,D} and Q_{j,i,jbD} of both gears, Q_lat,SD and Q_DP, as here.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..fluid import Oil, oil_from_spec
from ..geometry import gaps, smooth
from ..geometry.build import Geometry
from ..geometry.gearpair import backlash_takeup
from ..geometry.tables import COL, periodic_spline_m, spline_eval
from ..pump.model import Pump
from . import orifice as law
from . import topology as tp

Array = jax.Array

_MESH_COLUMNS = (
    "volume_1",
    "volume_2",
    "radial_d_1",
    "arc_d_1",
    "radial_s_1",
    "arc_s_1",
    "groove_d_1",
    "groove_s_1",
    "radial_d_2",
    "arc_d_2",
    "radial_s_2",
    "arc_s_2",
    "groove_d_2",
    "groove_s_2",
    "throat_c",
    "conn_c",
    "throat_b",
    "conn_b",
    "flank_radius",
    "lateral_mask_1",
    "lateral_mask_2",
)
_TIP_COLUMNS = ("tip_fp_1", "tip_fv_1", "tip_fp_2", "tip_fv_2", "tip_h_1", "tip_h_2")
HCOLUMNS = _MESH_COLUMNS + _TIP_COLUMNS
HCOL = {name: i for i, name in enumerate(HCOLUMNS)}

# Names of the flow paths in :func:`Hydraulics.flows` and the leakage report.
PATHS = (
    "radial_d",
    "radial_s",
    "groove_d",
    "groove_s",
    "chamber_chamber",
    "flank",
    "tip",
    "lateral",
    "drain",
    "suction_delivery",
)


class OperatingPoint(eqx.Module):
    """One operating point, in SI: shaft speed (rad/s), gauge pressures at the suction and
    delivery ports (Pa) and oil temperature (K). Batch it by giving arrays of equal shape."""

    speed: Array
    p_suction: Array
    p_delivery: Array
    temperature: Array


def operating_point(speed_rpm, p_delivery_bar, p_suction_bar=0.0, temperature_degC=40.0):
    """An :class:`OperatingPoint` from engineering units (gauge pressures)."""
    f = lambda x: jnp.asarray(x, dtype=jnp.float64)  # noqa: E731
    return OperatingPoint(
        speed=f(speed_rpm) * u.RPM,
        p_suction=f(p_suction_bar) * u.BAR,
        p_delivery=f(p_delivery_bar) * u.BAR,
        temperature=f(temperature_degC) + u.KELVIN,
    )


class Micromotion(eqx.Module):
    """Where the gears sit: each gear centre relative to its housing bore centre (m).

    ``offset_1`` = (-g_jb,h + ecc_x1, ecc_y1) and ``offset_2`` = (-g_jb,h + ecc_x2, ecc_y2)
    (thesis Eq. 61, with its slip fixed: gear 2's y uses ecc_y2).
    """

    offset_1: Array
    offset_2: Array


def bushing_micromotion(pump: Pump, ecc_1=(0.0, 0.0), ecc_2=(0.0, 0.0)) -> Micromotion:
    """Both gears pushed toward suction by the bushing gap, plus bearing eccentricities."""
    g = pump.housing.bushing_gap
    e1 = jnp.asarray(ecc_1, dtype=jnp.float64)
    e2 = jnp.asarray(ecc_2, dtype=jnp.float64)
    return Micromotion(
        offset_1=jnp.stack([-g + e1[0], e1[1]]), offset_2=jnp.stack([-g + e2[0], e2[1]])
    )


def effective_centre_distance(pump: Pump, mm: Micromotion):
    """I_wm = |O_g2 - O_g1| (Eq. 63)."""
    d = jnp.stack([0.0, pump.gears.centre_distance]) + mm.offset_2 - mm.offset_1
    return jnp.linalg.norm(d)


def tip_gaps(pump: Pump, geo: Geometry, mm: Micromotion, centre_distance, psi):
    """Tip gaps of the tooth between chambers i and i + 1 of each gear, for the reference
    chambers at the angles ``psi`` (any shape): a :class:`gaps.TipGap` per gear, shaped as psi."""
    z = pump.gears.teeth
    alpha = 2.0 * np.pi / z
    gap1 = backlash_takeup(pump.gears, centre_distance)
    h_tip = geo.tip_half_angle
    b1, b2 = geo.bores
    width = pump.gears.width
    closed = pump.leakage.tip.closed_below
    frac = pump.leakage.tip.min_length_fraction
    psi = jnp.asarray(psi)
    flat = jnp.reshape(psi, (-1,))
    # Gear 1: tooth R of V_1,1 (between chambers 1 and 2); gear 2: tooth T' of V_2,1.
    ax1 = 0.5 * np.pi - alpha + flat + gap1
    ax2 = -0.5 * np.pi + np.pi / z + alpha - flat

    def one(bore, offset, ax):
        return gaps.tip_gap(bore, offset, ax - h_tip, ax + h_tip, geo.r_a, width, closed, frac)

    t1 = jax.vmap(lambda a: one(b1, mm.offset_1, a))(ax1)
    t2 = jax.vmap(lambda a: one(b2, mm.offset_2, a))(ax2)

    def shaped(t):
        return jax.tree_util.tree_map(lambda x: jnp.reshape(x, psi.shape), t)

    return shaped(t1), shaped(t2)


def _tip_columns(pump: Pump, geo: Geometry, mm: Micromotion, centre_distance):
    """Tip-gap factors of the reference tips of both gears over the table grid."""
    n = geo.tables.points
    psi = jnp.arange(n) * (2.0 * np.pi / n)
    t1, t2 = tip_gaps(pump, geo, mm, centre_distance, psi)
    return jnp.stack([t1.fp, t1.fv, t2.fp, t2.fv, t1.height, t2.height], axis=1)


class Node(eqx.Module):
    """Geometry of every connection at one angle: what the pressures do not change.

    Orifices: area (m^2), hydraulic diameter (m); laminar paths: conductance (m^3; mass flow
    rho G dp / mu) and Couette factor (m^3 per rad; mass flow -rho omega F); volumes and their
    derivatives. Precomputed on the integrator's fixed nodes, outside the time-stepping loop.
    """

    area: Array
    dh: Array
    conductance: Array
    couette: Array
    volume: Array
    dvolume: Array


class Hydraulics(eqx.Module):
    """The chamber ODE of one pump at one micromotion: tables ready for the right-hand side.

    Build it with :func:`hydraulics`. ``node(phi)`` evaluates the geometry at an angle;
    ``rhs_node(node, p_bar, op)`` gives dp/dphi in bar/rad from it (the solvers precompute the
    nodes on their fixed grid); ``rhs(phi, p_bar, op)`` does both; ``flows(phi, p_pa, op)``
    gives the mass flow of every connection by path, for outputs and checks.
    """

    y: Array
    m: Array
    teeth: int = eqx.field(static=True)
    points: int = eqx.field(static=True)
    flank_formulation: int = eqx.field(static=True)
    groove_faces: int = eqx.field(static=True)
    oil: Oil
    width: Array
    centre_distance: Array
    lat_fp: Array
    lat_fv: Array
    drain: Array
    sd: Array
    v_suction: Array
    v_delivery: Array
    port_s_area: Array
    port_s_dh: Array
    port_d_area: Array
    port_d_dh: Array
    groove_d_limit: Array
    groove_s_limit: Array
    groove_d_dh: Array
    groove_s_dh: Array
    closed_below: Array
    cq_max: Array
    lambda_crit: Array
    flank_h_min: Array

    @property
    def size(self) -> int:
        return 2 * self.teeth + 2

    def _lookup(self, phi):
        z = self.teeth
        psi = phi - jnp.arange(z) * (2.0 * np.pi / z)
        return spline_eval(self.y, self.m, 2.0 * np.pi / self.points, psi)

    def node(self, phi) -> Node:
        z = self.teeth
        val, der = self._lookup(phi)

        # Interpolated tables may ring slightly below zero next to a corner (a throat closing,
        # an opening starting); quantities that cannot be negative are clipped.
        def c(name):
            v = val[:, HCOL[name]]
            return v if name.startswith("volume") else jnp.maximum(v, 0.0)

        w = self.width

        def opening(length):
            # A throat shorter than the closure threshold is closed (thesis: 1 um), with a C1
            # corner over half that threshold.
            return smooth.relu(length - self.closed_below, 0.5 * self.closed_below)

        def groove(overlap, limit):
            # The overlap, limited by the groove's cross-section (C1 corner over 5 %).
            x = jnp.maximum(overlap, 0.0)
            return self.groove_faces * jnp.maximum(smooth.smin(x, limit, 0.05 * limit), 0.0)

        arc_d = jnp.concatenate([c("arc_d_1"), c("arc_d_2")])
        arc_s = jnp.concatenate([c("arc_s_1"), c("arc_s_2")])
        g_d = jnp.concatenate(
            [
                groove(c("groove_d_1"), self.groove_d_limit),
                groove(c("groove_d_2"), self.groove_d_limit),
            ]
        )
        g_s = jnp.concatenate(
            [
                groove(c("groove_s_1"), self.groove_s_limit),
                groove(c("groove_s_2"), self.groove_s_limit),
            ]
        )
        lc = opening(c("throat_c")) * c("conn_c")
        hb = opening(c("throat_b")) * c("conn_b")
        if self.flank_formulation == 1:
            # Eq. 88 below h_flank,min, the orifice above: blended over +-10 % of h_flank,min.
            s = smooth.smoothstep((hb - self.flank_h_min) / (0.1 * self.flank_h_min))
            r_eq = jnp.maximum(c("flank_radius"), 1e-5)
            curved = 0.05 * w * hb**2.5 / jnp.sqrt(r_eq) * (1.0 - s)
        else:
            s = jnp.ones(z)
            curved = jnp.zeros(z)
        area = jnp.concatenate(
            [
                w * arc_d,
                w * arc_s,
                g_d,
                g_s,
                w * lc,
                w * hb * s,
                jnp.stack([self.port_s_area, self.port_d_area]),
            ]
        )
        dh = jnp.concatenate(
            [
                law.slot_diameter(w * arc_d, arc_d),
                law.slot_diameter(w * arc_s, arc_s),
                jnp.full(2 * z, self.groove_d_dh),
                jnp.full(2 * z, self.groove_s_dh),
                law.slot_diameter(w * lc, lc),
                law.slot_diameter(w * hb, hb),
                jnp.stack([self.port_s_dh, self.port_d_dh]),
            ]
        )
        mask = jnp.concatenate([c("lateral_mask_1"), c("lateral_mask_2")])
        conductance = jnp.concatenate(
            [
                c("tip_fp_1"),
                c("tip_fp_2"),
                2.0 * self.lat_fp * mask,
                jnp.full(2 * z, self.drain),
                self.sd[None],
                curved,
            ]
        )
        couette = jnp.concatenate(
            [
                c("tip_fv_1"),
                c("tip_fv_2"),
                2.0 * self.lat_fv * mask,
                jnp.zeros(2 * z + 1 + z),
            ]
        )
        volume = jnp.concatenate(
            [c("volume_1"), c("volume_2"), jnp.stack([self.v_suction, self.v_delivery])]
        )
        dvolume = jnp.concatenate(
            [der[:, HCOL["volume_1"]], der[:, HCOL["volume_2"]], jnp.zeros(2)]
        )
        return Node(area, dh, conductance, couette, volume, dvolume)

    def _mass_flows(self, nd: Node, p, op: OperatingPoint, fluid):
        """(orifice flows, laminar flows) in kg/s, each from its source to its destination."""
        pa, pb = tp.pair_pressures(p, op.p_suction, op.p_delivery, self.teeth)
        return self._pair_flows(nd, pa, pb, op, fluid)

    def _pair_flows(self, nd: Node, pa, pb, op: OperatingPoint, fluid):
        """:meth:`_mass_flows` from the pairs' (from, to) pressures: each path's flow depends
        on its own pair's two pressures only (what :meth:`rhs_jacobian` relies on)."""
        z = self.teeth
        pm = 0.5 * (pa + pb)
        dp = pa - pb
        rho = fluid.density(pm)
        mu = fluid.dynamic_viscosity(pm)
        # sqrt(2 / rho) rho / mu of the orifice law's laminar coefficient, once per pair.
        lam = jnp.sqrt(2.0 / rho) * rho / mu
        a = 2.0 * nd.dh * tp.per_path(lam, z, tp.ORIFICE_PAIRS) / self.lambda_crit
        rho_o = tp.per_path(rho, z, tp.ORIFICE_PAIRS)
        m_o = law.orifice_core(nd.area, a, tp.per_path(dp, z, tp.ORIFICE_PAIRS), rho_o, self.cq_max)
        rho_l = tp.per_path(rho, z, tp.LAMINAR_PAIRS)
        mu_l = tp.per_path(mu, z, tp.LAMINAR_PAIRS)
        dp_l = tp.per_path(dp, z, tp.LAMINAR_PAIRS)
        m_l = rho_l * (nd.conductance * dp_l / mu_l - op.speed * nd.couette)
        return m_o, m_l

    def rhs_node(self, nd: Node, p_bar, op: OperatingPoint, fluid=None):
        """dp/dphi in bar/rad at one node, for pressures in bar."""
        fluid = self.oil.at(op.temperature) if fluid is None else fluid
        p = p_bar * u.BAR
        m = self._mass_flows(nd, p, op, fluid)
        rho, k = fluid.density_and_bulk_modulus(p)
        return k / (rho * nd.volume) * self._bracket(nd, m, rho, op) / u.BAR

    def _bracket(self, nd: Node, m, rho, op: OperatingPoint):
        """net inflow / omega - rho dV/dphi (kg/rad) of every volume, from the paths' mass
        flows ``m`` (orifice, laminar): the chamber equation's bracket, which
        :meth:`rhs_node` and :meth:`rhs_jacobian` both scale by k / (rho V)."""
        return tp.net_inflow(*m, self.teeth) / op.speed - rho * nd.dvolume

    def rhs_jacobian(self, nd: Node, x, op: OperatingPoint, fluid, p_of, scale):
        """(f, df/dx) at one node and state ``x`` of the chamber equations written as
        f = scale(p) k / (rho V) (net inflow / omega - rho dV/dphi), p = p_of(x) the gauge
        pressures (Pa); ``p_of`` and ``scale`` act elementwise (the log state's
        :func:`.steady.log_jacobian`: scale = d ln p_air / dp).

        The Jacobian is assembled from each path's partial derivatives with respect to its two
        end pressures (a tangent of ones per end, since a path's flow depends on its own pair
        only), spread by the connection layout, instead of pushing one tangent per state
        through the oil's laws (``jax.jacfwd``, about six right-hand sides' work). The tests
        check it against ``jax.jacfwd``.
        """
        z = self.teeth

        def diagonal(xx):
            p = p_of(xx)
            rho, k = fluid.density_and_bulk_modulus(p)
            return p, scale(p) * k / (rho * nd.volume), rho

        (p, c, rho), (dp, dc, drho) = jax.jvp(diagonal, (x,), (jnp.ones_like(x),))
        pa, pb = tp.pair_pressures(p, op.p_suction, op.p_delivery, z)

        def flows(a, b):
            return self._pair_flows(nd, a, b, op, fluid)

        m = flows(pa, pb)
        ma = jax.jvp(lambda a: flows(a, pb), (pa,), (jnp.ones_like(pa),))[1]
        mb = jax.jvp(lambda b: flows(pa, b), (pb,), (jnp.ones_like(pb),))[1]
        rows_cols, sign = tp.jacobian_scatter(z)
        va, vb = jnp.concatenate(ma), jnp.concatenate(mb)
        vals = jnp.concatenate([va, vb, va, vb]) * sign
        n = x.shape[0]
        j_net = jnp.zeros(n * n + 1, p.dtype).at[rows_cols].add(vals)[:-1].reshape(n, n)
        balance = self._bracket(nd, m, rho, op)
        jac = (c / op.speed)[:, None] * j_net * dp[None, :]
        return c * balance, jac + jnp.diag(dc * balance - c * drho * nd.dvolume)

    def rhs(self, phi, p_bar, op: OperatingPoint):
        """dp/dphi in bar/rad at angle phi, for pressures in bar."""
        return self.rhs_node(self.node(phi), p_bar, op)

    def volumes(self, phi):
        nd = self.node(phi)
        return nd.volume, nd.dvolume

    def flows(self, phi, p, op: OperatingPoint):
        """Mass flows (kg/s) of every connection at phi, gauge pressures p (Pa), by path.

        Each path's array runs over its instances, "from a to b" as in
        :func:`.topology.connections`; ``"net"`` is the net inflow of every control volume.
        """
        z = self.teeth
        nd = self.node(phi)
        fluid = self.oil.at(op.temperature)
        m_o, m_l = self._mass_flows(nd, p, op, fluid)
        o_sl, _, _ = tp.layout(tp.connections(z)[0])
        l_sl, _, _ = tp.layout(tp.connections(z)[1])
        out = {k: m_o[a:b] for k, (a, b) in o_sl.items()}
        for k, (a, b) in l_sl.items():
            out[k] = m_l[a:b]
        out["flank"] = out["flank"] + out.pop("flank_curved")
        out["net"] = tp.net_inflow(m_o, m_l, z)
        return out


def _per_orifice(pump: Pump, field: str):
    """A law parameter for every orifice connection, in the order of
    :func:`.topology.connections`."""
    z = pump.gears.teeth
    lk = pump.leakage
    groups = {
        "radial_d": lk.radial,
        "radial_s": lk.radial,
        "groove_d": lk.grooves,
        "groove_s": lk.grooves,
        "chamber_chamber": lk.mesh,
        "flank": lk.flank,
        "suction_port": lk.ports,
        "delivery_port": lk.ports,
    }
    sizes = {k: len(v[0]) for k, v in tp.connections(z)[0].items()}
    return jnp.concatenate([jnp.full(sizes[k], getattr(o, field)) for k, o in groups.items()])


def hydraulics(pump: Pump, geo: Geometry, mm: Micromotion | None = None) -> Hydraulics:
    """The chamber ODE at a micromotion (default: the bushing gap toward suction only)."""
    mm = bushing_micromotion(pump) if mm is None else mm
    cd = effective_centre_distance(pump, mm)
    vals, _ = geo.tables.at_distance(cd)
    mesh = vals[:, jnp.asarray([COL[k] for k in _MESH_COLUMNS])]
    tips = _tip_columns(pump, geo, mm, cd)
    y = jnp.concatenate([mesh, tips], axis=1)
    h = 2.0 * np.pi / geo.tables.points
    m = periodic_spline_m(y, h)
    lk = pump.leakage
    lg = pump.lateral_gap
    hl = lg.height
    pr = pump.ports
    gr = pump.grooves

    def disc(d):
        return jnp.pi * d * d / 4.0

    def groove_dh(g):
        return 2.0 * g.width * g.depth / (g.width + g.depth)

    return Hydraulics(
        y=y,
        m=m,
        teeth=pump.gears.teeth,
        points=geo.tables.points,
        flank_formulation=lk.flank.formulation,
        groove_faces=gr.faces,
        oil=oil_from_spec(pump.fluid),
        width=pump.gears.width,
        centre_distance=cd,
        lat_fp=hl**3 / 12.0 * geo.lateral.sum_b_over_l,
        lat_fv=hl / 2.0 * geo.lateral.sum_rb,
        drain=2.0 * hl**3 / 12.0 * geo.drain,
        sd=2.0 * lg.sd_width * hl**3 / (12.0 * lg.sd_length),
        v_suction=disc(pr.suction_diameter) * pr.suction_length + pump.volumes.suction_extra,
        v_delivery=disc(pr.delivery_diameter) * pr.delivery_length + pump.volumes.delivery_extra,
        port_s_area=disc(pr.suction_diameter),
        port_s_dh=pr.suction_diameter,
        port_d_area=disc(pr.delivery_diameter),
        port_d_dh=pr.delivery_diameter,
        groove_d_limit=gr.delivery.width * gr.delivery.depth,
        groove_s_limit=gr.suction.width * gr.suction.depth,
        groove_d_dh=groove_dh(gr.delivery),
        groove_s_dh=groove_dh(gr.suction),
        closed_below=lk.tip.closed_below,
        cq_max=_per_orifice(pump, "cq_max"),
        lambda_crit=_per_orifice(pump, "lambda_crit"),
        flank_h_min=lk.flank.laminar_max_height,
    )
