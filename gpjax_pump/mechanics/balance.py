"""The mechanical balance of both gears over one pitch of the periodic steady state (thesis §3).

Given the chamber pressures over a pitch (the hydraulic orbit) and where the gears sit (the
micromotion), this computes, at every sample angle of the pitch:

* the pressure force and torque on each gear (Eq. 103-113), from the geometry's pressure-surface
  tables: every reference chamber's outline is split into classes (its own pressure, the two
  chambers of the other gear across its throats, the two half tip lands, delivery, suction;
  :data:`gpjax_pump.geometry.chambers.LOAD_CLASSES`), tabulated as force and torque per unit
  pressure. A half tip land carries the mean of the two chambers it separates (the thesis's
  S1ht); chamber i of a gear at shaft angle phi is the reference chamber at phi - i alpha;
* the viscous torques of the tip gaps (Eq. 114-122), of the lateral faces between chambers that
  are both at their largest volume (Eq. 123-127), of the drain annulus (Eq. 128-130) and of the
  journal bearings (Eq. 131-138, at the eccentricities given);
* the contact force along the line of action from the driven gear's torque balance
  (Eq. 139-142), the resultant gear forces (Eq. 156-157) and the shaft torque (Eq. 158), with
  the mesh loss of ISO/TR 14179-1 (Eq. 143-155) from the pitch means.

The journal bearings then take each gear's mean force (half per bearing) and return the
eccentricities that carry it (Booker, §4): that is the map the coupled steady state iterates to
its fixed point (:mod:`gpjax_pump.coupling`).

Torques are *resisting* torques, positive when they oppose the gear's rotation, as in
:mod:`.losses`; gear 1 (driving) turns counter-clockwise, gear 2 clockwise, so the resisting
pressure torque is -M1_p on gear 1 and +M2_p on gear 2 in the tables' counter-clockwise sign.

Choices beyond the thesis text:

* The mesh loss uses the pitch-mean transmitted torque and contact force: Eq. 144 is
  nonlinear in the contact force (through the Hertz pressure), and the instantaneous contact
  force of a trapped-volume peak is not what a disc-machine friction law was fitted to. The
  transmitted torque is the driven gear's resisting torque, what the contact force carries:
  Eq. 145 writes the torque resisting both gears, about twice that, but the driving gear's own
  pressure torque reaches the shaft without passing the mesh.
* The friction coefficient takes the contact's own surface speeds by default
  (``mechanics.sliding_velocity = "path-average"``, ``rolling_velocity = "profile"``; see
  :mod:`.mesh`): with the thesis's V_s = 0 and V_sum = 2 omega r_w the coefficient grows with
  speed, is singular near 5,300 rpm on ref-8.2cc and negative beyond.
* The theoretical torque uses the same displacement as the theoretical flow (Eq. 102), so that
  eta_total = eta_vol eta_hm holds exactly.
* ``torque_loss["pressure"]`` is the mean pressure torque in excess of the theoretical torque
  (compression of the trapped volume, leakage that loads the teeth): with the other parts the
  losses add up exactly to M_shaft - M_th.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import bearings as jb
from .. import units as u
from ..geometry import chambers as ch
from ..geometry import gaps
from ..geometry.build import Geometry
from ..geometry.tables import COL, periodic_spline_m, spline_eval
from ..hydraulics.model import Hydraulics, Micromotion, OperatingPoint, tip_gaps
from ..pump import involute
from ..pump.model import Pump
from . import losses, mesh

Array = jax.Array

LOSS_PARTS = ("pressure", "tip", "lateral", "drain", "journal", "mesh", "empirical")
# The stated validity of the Drozdov-Gavrikov coefficient, in the order of
# ``MechanicsResult.mesh_friction_flags``.
MESH_FRICTION_RANGES = (
    ("viscosity", "4-500 cSt"),
    ("hertz_pressure", "4,000-20,000 kgf/cm^2"),
    ("sum_velocity", "3-20 m/s"),
    ("denominator", "positive"),
)

_LOAD_COLUMNS = tuple(
    f"load_{g}_{k}_{q}" for g in (1, 2) for k in ch.LOAD_CLASSES for q in ("fx", "fy", "m")
) + ("lateral_mask_1", "lateral_mask_2")
_NL = len(ch.LOAD_CLASSES)


class MechanicsOptions(eqx.Module):
    """Which torque losses the balance includes (all by default), and the bearing limit.

    Switching every loss off leaves the pure pressure torque: the energy check of the tests.
    """

    tip: bool = eqx.field(static=True, default=True)
    lateral: bool = eqx.field(static=True, default=True)
    drain: bool = eqx.field(static=True, default=True)
    journal: bool = eqx.field(static=True, default=True)
    mesh: bool = eqx.field(static=True, default=True)
    eps_max: float = eqx.field(static=True, default=0.995)

    @classmethod
    def lossless(cls) -> MechanicsOptions:
        return cls(tip=False, lateral=False, drain=False, journal=False, mesh=False)


class MechanicsResult(eqx.Module):
    """The mechanical balance at one operating point (SI; index 0 driving gear, 1 driven).

    Attributes:
        torque: mean shaft torque (N m).
        theoretical_torque: V_d (p_D - p_S) / (2 pi), V_d of Eq. 102 (N m).
        hydromechanical_efficiency: theoretical over shaft torque.
        overall_efficiency: Q (p_D - p_S) / (M omega).
        torque_loss: mean loss torques by part (N m), keys :data:`LOSS_PARTS`; they add up to
            ``torque - theoretical_torque``.
        gear_force: mean resultant force on each gear (pressure plus contact), (2, 2) (N).
        pressure_force: mean pressure force on each gear, (2, 2) (N).
        contact_force: mean magnitude of the tooth contact force (N).
        gear_force_pitch: the resultant forces over the pitch, (steps, 2, 2) (N).
        pressure_torque_pitch: resisting pressure torque of each gear over the pitch, (steps, 2).
        shaft_torque_pitch: shaft torque over the pitch, (steps,) (N m).
        eccentricity_ratio, attitude_angle: of each gear's bearings under its mean force.
        bearing_offset: journal centre minus bushing centre the bearings settle at, (2, 2) (m).
        centre_offset: gear centre minus bore centre at the micromotion given (incl. g_jb,h).
        min_film: minimum film of each gear's bearings (m).
        bearing_result: ``bearings.OK`` or ``bearings.OVERLOADED`` per gear.
        effective_centre_distance: I_wm of the micromotion given (m).
        flank_gap: normal backlash at that centre distance (m).
        mesh_friction: the Drozdov-Gavrikov coefficient f_m; ``mesh_friction_valid`` whether
            its inputs lie inside the formula's stated ranges, ``mesh_friction_flags`` which
            (:data:`MESH_FRICTION_RANGES`: viscosity, Hertz pressure, sum velocity, a positive
            denominator).
        mesh_transmitted_torque: the torque the mesh passes to the driven gear, the T1 of the
            mesh loss (Eq. 144-145): the driven gear's mean resisting torque (N m).
        tip_interference: for each gear, how far its tip circle at the micromotion given
            reaches beyond the bore (m) and over what angle of the wall (rad), (2, 2); the tip
            gaps treat that arc as a bore worn to the tips, in contact
            (:func:`gpjax_pump.geometry.gaps.tip_interference`).
    """

    torque: Array
    theoretical_torque: Array
    hydromechanical_efficiency: Array
    overall_efficiency: Array
    torque_loss: dict
    gear_force: Array
    pressure_force: Array
    contact_force: Array
    gear_force_pitch: Array
    pressure_torque_pitch: Array
    shaft_torque_pitch: Array
    eccentricity_ratio: Array
    attitude_angle: Array
    bearing_offset: Array
    centre_offset: Array
    min_film: Array
    bearing_result: Array
    effective_centre_distance: Array
    flank_gap: Array
    mesh_friction: Array
    mesh_friction_valid: Array
    mesh_friction_flags: Array
    mesh_transmitted_torque: Array
    tip_interference: Array
    mesh_friction_law: str = eqx.field(static=True, default="")


def _class_pressures(p, z):
    """Pressure of each load class of every chamber, (steps, z, classes) per gear."""
    p1, p2 = p[:, :z], p[:, z : 2 * z]
    ps = jnp.broadcast_to(p[:, 2 * z, None], p1.shape)
    pd = jnp.broadcast_to(p[:, 2 * z + 1, None], p1.shape)

    def prev(x):  # x[i - 1]
        return jnp.roll(x, 1, axis=1)

    def nxt(x):  # x[i + 1]
        return jnp.roll(x, -1, axis=1)

    # Partners: V_1,i faces V_2,i-1 (L, flank side) and V_2,i (R, contact side); V_2,i faces
    # V_1,i+1 (L) and V_1,i (R). Tip lands: gear 1's L tooth separates i from i-1, R from i+1;
    # gear 2 the other way round (see chambers.LOAD_CLASSES and the hydraulics' connections).
    c1 = [p1, prev(p2), p2, 0.5 * (p1 + prev(p1)), 0.5 * (p1 + nxt(p1)), pd, ps]
    c2 = [p2, nxt(p1), p1, 0.5 * (p2 + nxt(p2)), 0.5 * (p2 + prev(p2)), pd, ps]
    return jnp.stack(c1, axis=-1), jnp.stack(c2, axis=-1)


def pressure_loads(geo: Geometry, centre_distance, p_pitch):
    """Pressure force (x, y) and counter-clockwise torque on each gear over the pitch samples.

    ``p_pitch`` (steps, 2z + 2): gauge pressures at phi_k = (k + 1) alpha / steps. Returns
    ``(loads (steps, 2, 3), lateral masks (steps, 2, z))``.
    """
    z = geo.teeth
    steps = p_pitch.shape[0]
    alpha = 2.0 * np.pi / z
    n = geo.tables.points
    h = 2.0 * np.pi / n
    vals, _ = geo.tables.at_distance(centre_distance)
    y = vals[:, np.asarray([COL[c] for c in _LOAD_COLUMNS])]
    m = periodic_spline_m(y, h)
    phi = alpha * (np.arange(steps) + 1.0) / steps
    psi = jnp.asarray(phi[:, None] - np.arange(z)[None, :] * alpha)
    val, _ = spline_eval(y, m, h, psi)  # (steps, z, cols)
    k = 3 * _NL
    tab1 = val[..., :k].reshape(steps, z, _NL, 3)
    tab2 = val[..., k : 2 * k].reshape(steps, z, _NL, 3)
    c1, c2 = _class_pressures(p_pitch, z)
    f1 = jnp.einsum("kicq,kic->kq", tab1, c1)
    f2 = jnp.einsum("kicq,kic->kq", tab2, c2)
    masks = jnp.clip(jnp.moveaxis(val[..., 2 * k :], -1, 1), 0.0, 1.0)  # (steps, 2, z)
    return jnp.stack([f1, f2], axis=1), masks


def bearing_of(pump: Pump) -> jb.JournalBearing:
    return jb.JournalBearing.from_spec(pump.bearings)


def bearing_eccentricities(pump: Pump, gear_force, op: OperatingPoint, fluid, opts):
    """Both gears' bearings under their mean forces (each gear runs in two bearings)."""
    mu = fluid.dynamic_viscosity(op.p_suction)
    b = bearing_of(pump)
    omega = jnp.stack([op.speed, -op.speed])  # gear 1 counter-clockwise, gear 2 clockwise
    return jax.vmap(lambda f, w: jb.solve(0.5 * f, w, mu, b, eps_max=opts.eps_max))(
        gear_force, omega
    )


def balance(
    pump: Pump,
    geo: Geometry,
    hyd: Hydraulics,
    op: OperatingPoint,
    p_pitch,
    mm: Micromotion,
    flow,
    opts: MechanicsOptions,
) -> MechanicsResult:
    """Forces, torques and bearing equilibria over one pitch (jit- and vmap-able).

    ``p_pitch`` are the orbit's pressures over the pitch (Pa, (steps, 2z + 2), the hydraulic
    result's ``pitch_pressures``); ``mm`` the micromotion the orbit was solved at, whose
    eccentricities set the journal friction; ``flow`` the mean delivered flow (m^3/s).
    """
    z = pump.gears.teeth
    g = pump.gears
    steps = p_pitch.shape[0]
    alpha = 2.0 * np.pi / z
    omega = op.speed
    fluid = hyd.oil.at(op.temperature)
    cd = hyd.centre_distance
    width = g.width
    h_lat = pump.lateral_gap.height

    loads, masks = pressure_loads(geo, cd, p_pitch)
    t_press = jnp.stack([-loads[:, 0, 2], loads[:, 1, 2]], axis=1)  # (steps, 2) resisting

    # Viscous torques per gear over the pitch, (steps, 2).
    chambers = jnp.stack([p_pitch[:, :z], p_pitch[:, z : 2 * z]], axis=1)  # (steps, 2, z)
    ahead_minus_behind = chambers - jnp.roll(chambers, -1, axis=2)  # p_i - p_i+1
    mu_mid = fluid.dynamic_viscosity(0.5 * (chambers + jnp.roll(chambers, -1, axis=2)))
    zeros = jnp.zeros((steps, 2))
    if opts.tip:
        phi = alpha * (np.arange(steps) + 1.0) / steps
        psi = jnp.asarray(phi[:, None] - np.arange(z)[None, :] * alpha)
        tips = tip_gaps(pump, geo, mm, cd, psi)
        per_tip = jnp.stack(
            [
                t.present
                * losses.tip_shear_torque(
                    t.height,
                    t.length,
                    ahead_minus_behind[:, j],
                    mu_mid[:, j],
                    omega,
                    geo.r_a,
                    width,
                    pump.leakage.tip.closed_below,
                )
                for j, t in enumerate(tips)
            ],
            axis=1,
        )
        t_tip = jnp.sum(per_tip, axis=2)
    else:
        t_tip = zeros
    if opts.lateral:
        lat = losses.lateral_shear_torque(
            h_lat,
            ahead_minus_behind,
            mu_mid,
            omega,
            geo.lateral.sum_rb,
            geo.lateral.sum_lbr2,
        )
        t_lat = jnp.sum(masks * lat, axis=2)
    else:
        t_lat = zeros
    mu_s = fluid.dynamic_viscosity(op.p_suction)
    if opts.drain:
        r_hole = pump.lateral_gap.drain_inner_radius
        t_drain = losses.drain_shear_torque(h_lat, mu_s, omega, geo.r_root, r_hole)
        t_drain = jnp.broadcast_to(t_drain, (2,))
    else:
        t_drain = jnp.zeros(2)
    b = bearing_of(pump)
    ecc_in = jnp.stack([mm.offset_1, mm.offset_2]) + jnp.stack([pump.housing.bushing_gap, 0.0])
    eps_in = jnp.linalg.norm(ecc_in, axis=1) / b.clearance
    if opts.journal:
        # Two bearings per gear, each at the eccentricity the gear sits at.
        t_journal = 2.0 * jb.friction_torque(jnp.minimum(eps_in, 1.0 - 1e-9), omega, mu_s, b)
    else:
        t_journal = jnp.zeros(2)
    t_visc = t_tip + t_lat + t_drain[None] + t_journal[None]
    t_res = t_press + t_visc  # (steps, 2)

    # The contact force passes the driven gear's resisting torque to the driving gear.
    alpha_w = involute.working_pressure_angle(cd, g.module, z, g.pressure_angle)
    r_b = geo.r_base
    f_contact = losses.contact_force(t_res[:, 1], r_b)
    fc1, fc2 = losses.contact_force_vectors(f_contact, alpha_w)
    f_gear = loads[:, :, :2] + jnp.stack([fc1, fc2], axis=1)  # (steps, 2, 2)
    f_mean = jnp.mean(f_gear, axis=0)

    sol = bearing_eccentricities(pump, f_mean, op, fluid, opts)

    # What the mesh transmits is the driven gear's resisting torque (the contact force on its
    # base circle); the driving gear's own pressure torque goes straight to the shaft.
    t_transmitted = jnp.mean(t_res[:, 1])
    f_c_mean = jnp.mean(f_contact)
    r_w = 0.5 * cd
    nu_cst = fluid.dynamic_viscosity(op.p_suction) / fluid.density(op.p_suction) / u.CST
    if opts.mesh:
        m_mesh, info = mesh.mesh_loss_torque(
            t_transmitted,
            nu_cst,
            omega,
            r_w,
            geo.r_a,
            alpha_w,
            width,
            r_b,
            pump.mechanics.youngs_modulus,
            pump.mechanics.poisson_ratio,
            jnp.maximum(f_c_mean, 1e-6),
            mode=pump.mechanics.sliding_velocity,
            rolling=pump.mechanics.rolling_velocity,
        )
        fr = info.friction
        f_m, f_ok = info.f_m, info.valid
        f_flags = jnp.stack([fr.viscosity_ok, fr.pressure_ok, fr.rolling_ok, fr.denominator_ok])
    else:
        m_mesh, f_m, f_ok = jnp.asarray(0.0), jnp.asarray(0.0), jnp.asarray(True)
        f_flags = jnp.ones(4, dtype=bool)
    dp = op.p_delivery - op.p_suction
    t_th = losses.theoretical_torque(geo.sealed_displacement, dp)
    # Beyond the thesis: Wilson's empirical friction, a constant and a part proportional to
    # the pressure difference, for the bushing faces' mixed and boundary friction that §8.3
    # names as the model's missing torque. Both default to 0; they load the shaft only (their
    # reaction is in the housing, not in the mesh or the bearings).
    m_emp = pump.mechanics.coulomb_torque + pump.mechanics.pressure_friction * jnp.abs(t_th)
    shaft = t_res[:, 0] + t_res[:, 1] + m_mesh + m_emp
    torque = jnp.mean(shaft)
    eta_hm = t_th / torque
    eta_total = flow * dp / (torque * omega)
    parts = {
        "pressure": jnp.mean(jnp.sum(t_press, axis=1)) - t_th,
        "tip": jnp.mean(jnp.sum(t_tip, axis=1)),
        "lateral": jnp.mean(jnp.sum(t_lat, axis=1)),
        "drain": jnp.sum(t_drain),
        "journal": jnp.sum(t_journal),
        "mesh": m_mesh,
        "empirical": m_emp,
    }
    return MechanicsResult(
        torque=torque,
        theoretical_torque=t_th,
        hydromechanical_efficiency=eta_hm,
        overall_efficiency=eta_total,
        torque_loss=parts,
        gear_force=f_mean,
        pressure_force=jnp.mean(loads[:, :, :2], axis=0),
        contact_force=f_c_mean,
        gear_force_pitch=f_gear,
        pressure_torque_pitch=t_press,
        shaft_torque_pitch=shaft,
        eccentricity_ratio=sol.eccentricity_ratio,
        attitude_angle=sol.attitude_angle,
        bearing_offset=sol.offset,
        centre_offset=jnp.stack([mm.offset_1, mm.offset_2]),
        min_film=sol.min_film,
        bearing_result=sol.result,
        effective_centre_distance=cd,
        flank_gap=involute.normal_backlash(cd, g.module, z, g.pressure_angle, g.profile_shift),
        mesh_friction=f_m,
        mesh_friction_valid=f_ok,
        mesh_friction_flags=f_flags,
        mesh_transmitted_torque=t_transmitted,
        tip_interference=jnp.stack(
            [
                jnp.stack(gaps.tip_interference(bore, offset, geo.r_a))
                for bore, offset in zip(geo.bores, (mm.offset_1, mm.offset_2), strict=True)
            ]
        ),
        mesh_friction_law=mesh_friction_law(pump) if opts.mesh else "none",
    )


def mesh_friction_law(pump: Pump) -> str:
    """The mesh friction law a pump's balance uses, in words (for reports)."""
    m = pump.mechanics
    return (
        f"Drozdov-Gavrikov, sliding velocity {m.sliding_velocity}, "
        f"sum velocity {m.rolling_velocity}"
    )
