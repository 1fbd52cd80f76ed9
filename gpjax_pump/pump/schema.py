"""The pump-file contract: every key a pump TOML file may hold, with its unit, type and range.

A key's name carries its unit (``module_mm``, ``height_mm``, ``air_content``...). Later tools and
users address parameters by these dotted names (``--set gears.width_mm=15``, calibration of
``leakage.flank.cq_max``), so the names are part of the public API. Each key maps to one field of
the frozen Modules in :mod:`gpjax_pump.pump.model`, where the value is stored in SI; the unit
suffixes and their SI scales are those of :data:`gpjax_pump.edges.units.UNITS`, shared with the
bench files and the command line.

``origin`` records where a default comes from: ``"thesis"`` when the thesis states it, ``"ours"``
when it is our assumption (the reason is in ``doc`` or in the reference pump files).
"""

from __future__ import annotations

import dataclasses
import math

from ..edges import Quantity


@dataclasses.dataclass(frozen=True, kw_only=True)
class FieldSpec(Quantity):
    """One key of a pump file: a :class:`~gpjax_pump.edges.Quantity` named by its dotted key.

    Attributes (besides those of :class:`~gpjax_pump.edges.Quantity`: ``unit``, a key of
    :data:`gpjax_pump.edges.units.UNITS`; ``kind``; the range ``low``/``high`` in file units,
    ``None`` for unbounded, made strict by ``low_open``/``high_open``; ``choices`` of an
    enumeration):
        path: attribute path into :class:`~gpjax_pump.pump.model.Pump`, e.g. ``("gears",
            "module")``.
        default: value used when the key is absent; ``None`` means the key is required.
        doc: what the key means, for error messages and the README.
        origin: ``"thesis"`` or ``"ours"``.
        differentiable: whether calibration may fit the key.

    The dotted name is ``key`` (the quantity's ``name``), e.g. ``"gears.module_mm"``. A pump
    file's messages write a unit as the key does (``cm3``, not ``cm^3``), so a spec's
    ``unit_text`` is its suffix.
    """

    path: tuple[str, ...]
    default: object = None
    doc: str = ""
    origin: str = "ours"
    differentiable: bool = True

    def __post_init__(self):
        if self.unit_text is None:
            object.__setattr__(self, "unit_text", self.unit)

    @property
    def key(self) -> str:
        return self.name


def _f(key, path, unit="", low=None, high=None, default=None, doc="", origin="ours", **kw):
    return FieldSpec(
        key, unit, "float", low, high, path=path, default=default, doc=doc, origin=origin, **kw
    )


def _i(key, path, low=None, high=None, default=None, doc="", origin="ours", choices=None):
    return FieldSpec(
        key,
        "",
        "int",
        low,
        high,
        choices=choices,
        path=path,
        default=default,
        doc=doc,
        origin=origin,
        differentiable=False,
    )


def _s(key, path, choices, default=None, doc="", origin="ours"):
    return FieldSpec(
        key,
        kind="str",
        choices=choices,
        path=path,
        default=default,
        doc=doc,
        origin=origin,
        differentiable=False,
    )


FIELDS: tuple[FieldSpec, ...] = (
    # --- metadata ------------------------------------------------------------------------------
    FieldSpec(
        "pump.name",
        kind="str",
        path=("name",),
        default="unnamed",
        doc="name of the pump",
        differentiable=False,
    ),
    FieldSpec(
        "pump.description",
        kind="str",
        path=("description",),
        default="",
        doc="free text",
        differentiable=False,
    ),
    _f(
        "pump.nominal_displacement_cc",
        ("nominal_displacement",),
        "cc",
        0.0,
        10000.0,
        default=0.0,
        doc="the stated (catalogue) displacement every efficiency is computed against; "
        "0: not stated, the model's own ISO 8426 derived displacement is used",
    ),
    # --- gears (both identical) ----------------------------------------------------------------
    _i(
        "gears.teeth",
        ("gears", "teeth"),
        6,
        40,
        doc="number of teeth z of each gear",
        origin="thesis",
    ),
    _f(
        "gears.module_mm",
        ("gears", "module"),
        "mm",
        0.2,
        20.0,
        low_open=True,
        doc="module m of the rack cutter",
    ),
    _f(
        "gears.pressure_angle_deg",
        ("gears", "pressure_angle"),
        "deg",
        10.0,
        35.0,
        doc="pressure angle alpha_c of the rack cutter",
    ),
    _f(
        "gears.profile_shift",
        ("gears", "profile_shift"),
        "",
        -1.0,
        1.5,
        doc="profile shift coefficient x of both gears (thesis §2.2.1)",
    ),
    _f(
        "gears.width_mm",
        ("gears", "width"),
        "mm",
        0.5,
        500.0,
        doc="axial width b (L_axis) of the gears",
    ),
    _f(
        "gears.centre_distance_mm",
        ("gears", "centre_distance"),
        "mm",
        1.0,
        2000.0,
        doc="nominal working centre distance I_w between the housing bores",
    ),
    # --- rack cutter ---------------------------------------------------------------------------
    _f(
        "tool.addendum_coeff",
        ("tool", "addendum_coeff"),
        "",
        0.5,
        2.0,
        doc="tool addendum ad_c / m: cuts the gear root",
    ),
    _f(
        "tool.dedendum_coeff",
        ("tool", "dedendum_coeff"),
        "",
        0.5,
        2.0,
        doc="tool dedendum dd_c / m: sets the gear tip",
    ),
    _f(
        "tool.tip_radius_coeff",
        ("tool", "tip_radius_coeff"),
        "",
        0.0,
        0.6,
        doc="tool tip radius r_u / m (0 for a sharp tool)",
    ),
    # --- housing -------------------------------------------------------------------------------
    _f(
        "housing.tip_clearance_mm",
        ("housing", "tip_clearance"),
        "mm",
        0.0,
        1.0,
        low_open=True,
        doc="radial clearance between the bore and the tip circle, R_bore - r_a (with a "
        "bore profile: that of the housing as machined, the reference of its wear)",
    ),
    _f(
        "housing.bushing_gap_mm",
        ("housing", "bushing_gap"),
        "mm",
        0.0,
        1.0,
        doc="radial gap g_jb,h between the floating bushings and the housing bores",
    ),
    _f(
        "housing.delivery_wall_end_deg",
        ("housing", "delivery_wall_end"),
        "deg",
        0.0,
        180.0,
        doc="angle from the line of centres, at each bore centre, where the bore wall ends on "
        "the delivery side (points P_D1, P_D2 of the thesis's Fig. 26)",
    ),
    _f(
        "housing.suction_wall_end_deg",
        ("housing", "suction_wall_end"),
        "deg",
        0.0,
        180.0,
        doc="angle from the line of centres where the bore wall ends on the suction side "
        "(points P_S1, P_S2)",
    ),
    FieldSpec(
        "housing.bore_profile_file",
        kind="str",
        path=("housing", "bore_profile_file"),
        default="",
        differentiable=False,
        doc="CSV of the bore radius against theta for both gears (columns theta_deg, "
        "radius_driving_mm, radius_driven_mm; theta = 0 where the housing starts on the "
        "suction side), relative to the pump file: a worn or measured housing. Empty: "
        "circular bores of radius r_a + tip_clearance",
    ),
    # --- journal bearings ----------------------------------------------------------------------
    _f(
        "bearings.journal_diameter_mm",
        ("bearings", "journal_diameter"),
        "mm",
        1.0,
        500.0,
        doc="journal (shaft) diameter d_shaft",
    ),
    _f(
        "bearings.length_mm",
        ("bearings", "length"),
        "mm",
        0.5,
        500.0,
        doc="axial length l_jb of each of the four journal bearings",
    ),
    _f(
        "bearings.radial_clearance_mm",
        ("bearings", "radial_clearance"),
        "mm",
        0.0,
        1.0,
        low_open=True,
        doc="radial clearance c_jb = r_bearing - r_shaft",
    ),
    _s(
        "bearings.model",
        ("bearings", "model"),
        ("short", "long"),
        default="short",
        doc="short (Ocvirk) or long (Sommerfeld) bearing solution",
        origin="thesis",
    ),
    _s(
        "bearings.film",
        ("bearings", "film"),
        ("pi", "2pi"),
        default="pi",
        doc="pi (Guembel, ruptured) or 2pi (full Sommerfeld) oil film",
        origin="thesis",
    ),
    FieldSpec(
        "bearings.finite_length_correction",
        kind="bool",
        path=("bearings", "finite_length_correction"),
        default=True,
        differentiable=False,
        doc="apply Booker's finite-length factor Pi (Eq. 174) to the long solution",
    ),
    # --- lateral gap ---------------------------------------------------------------------------
    _f(
        "lateral_gap.height_mm",
        ("lateral_gap", "height"),
        "mm",
        0.0,
        0.05,
        low_open=True,
        # The lateral gaps are laminar (Poiseuille plus Couette). Their Reynolds number grows
        # as h^3: about 1,000 at 0.05 mm, 320 bar and 90 degC, near the slot's transition,
        # and 8,000 at 0.1 mm, where the law leaks more than the pump displaces.
        doc="height h_lat of the lateral gaps between gear faces and bushings (both faces); "
        "at most 0.05 mm, where the laminar gap law still holds",
        origin="thesis",
    ),
    _f(
        "lateral_gap.drain_inner_radius_mm",
        ("lateral_gap", "drain_inner_radius"),
        "mm",
        0.1,
        500.0,
        doc="radius r_hole,jb where the drain lateral gap begins",
    ),
    _f(
        "lateral_gap.drain_width_factor",
        ("lateral_gap", "drain_width_factor"),
        "",
        0.0,
        1.0,
        default=0.4,
        doc="fraction of the root pitch 2 pi r_r / z that leaks to the drain (Eq. 86)",
        origin="thesis",
    ),
    _f(
        "lateral_gap.sd_width_mm",
        ("lateral_gap", "sd_width"),
        "mm",
        0.0,
        100.0,
        doc="width b_lat,SD of the suction-delivery lateral rectangle in the mesh zone (Eq. 87)",
    ),
    _f(
        "lateral_gap.sd_length_mm",
        ("lateral_gap", "sd_length"),
        "mm",
        0.01,
        100.0,
        doc="length l_lat,SD of the suction-delivery lateral rectangle (Eq. 87)",
    ),
    # --- orifice laws --------------------------------------------------------------------------
    _f(
        "leakage.radial.cq_max",
        ("leakage", "radial", "cq_max"),
        "",
        0.0,
        1.0,
        low_open=True,
        default=0.7,
        doc="c_q,max of the radial chamber-port openings (Eq. 70)",
        origin="thesis",
    ),
    _f(
        "leakage.radial.lambda_crit",
        ("leakage", "radial", "lambda_crit"),
        "",
        1.0,
        1e5,
        default=100.0,
        doc="critical flow number of the radial openings",
        origin="thesis",
    ),
    _f(
        "leakage.grooves.cq_max",
        ("leakage", "grooves", "cq_max"),
        "",
        0.0,
        1.0,
        low_open=True,
        default=0.7,
        doc="c_q,max of the relief-groove openings",
        origin="thesis",
    ),
    _f(
        "leakage.grooves.lambda_crit",
        ("leakage", "grooves", "lambda_crit"),
        "",
        1.0,
        1e5,
        default=1000.0,
        doc="critical flow number of the relief grooves",
        origin="thesis",
    ),
    _f(
        "leakage.ports.cq_max",
        ("leakage", "ports", "cq_max"),
        "",
        0.0,
        1.0,
        low_open=True,
        default=0.7,
        doc="c_q,max of the suction and delivery ports (Eq. 97, 99)",
        origin="thesis",
    ),
    _f(
        "leakage.ports.lambda_crit",
        ("leakage", "ports", "lambda_crit"),
        "",
        1.0,
        1e5,
        default=1000.0,
        doc="critical flow number of the ports",
        origin="thesis",
    ),
    _f(
        "leakage.mesh.cq_max",
        ("leakage", "mesh", "cq_max"),
        "",
        0.0,
        1.0,
        low_open=True,
        default=0.7,
        doc="c_q,max of the opening between the i-th chambers of both gears (Eq. 73)",
        origin="thesis",
    ),
    _f(
        "leakage.mesh.lambda_crit",
        ("leakage", "mesh", "lambda_crit"),
        "",
        1.0,
        1e5,
        default=100.0,
        doc="critical flow number of the chamber-chamber opening (Eq. 73 uses "
        "Eq. 69's law; we take the radial value)",
    ),
    _i(
        "leakage.flank.formulation",
        ("leakage", "flank", "formulation"),
        choices=(1, 2),
        default=1,
        doc="1: curved laminar gap with an orifice above h_flank,min (Eq. 88-89); "
        "2: orifice (Eq. 90-92)",
        origin="thesis",
    ),
    _f(
        "leakage.flank.cq_max",
        ("leakage", "flank", "cq_max"),
        "",
        0.0,
        1.0,
        low_open=True,
        default=0.7,
        doc="c_q,max of the flank orifice",
        origin="thesis",
    ),
    _f(
        "leakage.flank.lambda_crit",
        ("leakage", "flank", "lambda_crit"),
        "",
        1.0,
        1e6,
        default=1000.0,
        doc="critical flow number of the flank orifice",
        origin="thesis",
    ),
    _f(
        "leakage.flank.laminar_max_height_mm",
        ("leakage", "flank", "laminar_max_height"),
        "mm",
        0.0,
        5.0,
        low_open=True,
        default=0.15,
        doc="h_flank,min of Formulation 1: above it the flank gap is an orifice",
    ),
    _f(
        "leakage.tip.closed_below_um",
        ("leakage", "tip", "closed_below"),
        "um",
        0.0,
        100.0,
        default=1.0,
        doc="tip gaps thinner than this count as closed",
        origin="thesis",
    ),
    _f(
        "leakage.tip.min_length_fraction",
        ("leakage", "tip", "min_length_fraction"),
        "",
        0.01,
        1.0,
        default=0.2,
        doc="floor of the tip-gap length as a fraction of l_tip,max",
        origin="thesis",
    ),
    # --- relief grooves on the bushing faces ---------------------------------------------------
    _f(
        "grooves.delivery.distance_mm",
        ("grooves", "delivery", "distance"),
        "mm",
        0.0,
        500.0,
        low_open=True,
        doc="distance of the delivery groove's edge from the line of centres",
    ),
    _f(
        "grooves.delivery.width_mm",
        ("grooves", "delivery", "width"),
        "mm",
        0.0,
        500.0,
        doc="extent of the delivery groove along the line of centres, centred on the pitch point",
    ),
    _f(
        "grooves.delivery.depth_mm",
        ("grooves", "delivery", "depth"),
        "mm",
        0.0,
        100.0,
        doc="depth of the delivery groove into the bushing face",
    ),
    _f(
        "grooves.suction.distance_mm",
        ("grooves", "suction", "distance"),
        "mm",
        0.0,
        500.0,
        low_open=True,
        doc="distance of the suction groove's edge from the line of centres",
    ),
    _f(
        "grooves.suction.width_mm",
        ("grooves", "suction", "width"),
        "mm",
        0.0,
        500.0,
        doc="extent of the suction groove along the line of centres, centred on the pitch point",
    ),
    _f(
        "grooves.suction.depth_mm",
        ("grooves", "suction", "depth"),
        "mm",
        0.0,
        100.0,
        doc="depth of the suction groove into the bushing face",
    ),
    _i(
        "grooves.faces",
        ("grooves", "faces"),
        choices=(1, 2),
        default=2,
        doc="bushing faces that carry the grooves (2: both bushings)",
    ),
    # --- ports and constant volumes ------------------------------------------------------------
    _f(
        "ports.suction_diameter_mm",
        ("ports", "suction_diameter"),
        "mm",
        0.5,
        500.0,
        doc="suction port diameter",
    ),
    _f(
        "ports.suction_length_mm",
        ("ports", "suction_length"),
        "mm",
        0.0,
        2000.0,
        doc="suction port length (V_s0 = pi d^2 / 4 * length)",
    ),
    _f(
        "ports.delivery_diameter_mm",
        ("ports", "delivery_diameter"),
        "mm",
        0.5,
        500.0,
        doc="delivery port diameter",
    ),
    _f(
        "ports.delivery_length_mm",
        ("ports", "delivery_length"),
        "mm",
        0.0,
        2000.0,
        doc="delivery port length (V_d0)",
    ),
    _f(
        "volumes.delivery_extra_cm3",
        ("volumes", "delivery_extra"),
        "cm3",
        0.0,
        1e5,
        doc="constant part V_d1 of the delivery volume (from CAD)",
    ),
    _f(
        "volumes.suction_extra_cm3",
        ("volumes", "suction_extra"),
        "cm3",
        0.0,
        1e5,
        doc="constant part V_s1 of the suction volume (from CAD)",
    ),
    # --- fluid ---------------------------------------------------------------------------------
    _s(
        "fluid.name",
        ("fluid", "name"),
        ("ISO VG 46",),
        default="ISO VG 46",
        doc="the oil",
        origin="thesis",
    ),
    _f(
        "fluid.air_content",
        ("fluid", "air_content"),
        "",
        0.0,
        0.2,
        default=0.001,
        doc="entrained air, volume fraction at atmospheric pressure",
        origin="thesis",
    ),
    _f(
        "fluid.polytropic_index",
        ("fluid", "polytropic_index"),
        "",
        1.0,
        1.4,
        default=1.4,
        doc="polytropic index of the entrained air",
        origin="thesis",
    ),
    # --- mechanics -----------------------------------------------------------------------------
    _s(
        "mechanics.sliding_velocity",
        ("mechanics", "sliding_velocity"),
        ("path-average", "pitch-point"),
        default="path-average",
        doc="sliding velocity in the Drozdov-Gavrikov mesh friction coefficient: the mean of "
        "2 omega s along the path of contact, or the thesis's zero pitch-point value (which, "
        "with the pitch-line rolling speed, turns the coefficient negative at high speed)",
    ),
    _s(
        "mechanics.rolling_velocity",
        ("mechanics", "rolling_velocity"),
        ("profile", "pitch-line"),
        default="profile",
        doc="sum velocity in the Drozdov-Gavrikov coefficient: the surface speeds of the "
        "contact, omega (rho1 + rho2) = 2 omega r_w sin(alpha_w), as on the disc machine the "
        "law was fitted on, or the thesis's pitch-line value 2 omega r_w",
    ),
    _f(
        "mechanics.youngs_modulus_GPa",
        ("mechanics", "youngs_modulus"),
        "GPa",
        1.0,
        1000.0,
        default=210.0,
        doc="Young's modulus of the gears (Hertz width, Eq. 155)",
        origin="thesis",
    ),
    _f(
        "mechanics.poisson_ratio",
        ("mechanics", "poisson_ratio"),
        "",
        0.0,
        0.5,
        high_open=True,
        default=0.3,
        doc="Poisson's ratio of the gears",
        origin="thesis",
    ),
    # Empirical loss terms beyond the thesis (default off), for calibration to measured torque.
    _f(
        "mechanics.coulomb_torque_Nm",
        ("mechanics", "coulomb_torque"),
        "Nm",
        0.0,
        100.0,
        default=0.0,
        doc="empirical constant friction torque T_c added to the shaft torque (Wilson's "
        "Coulomb term; the bushings' mixed and boundary friction the thesis's model lacks, "
        "§8.3); 0: off",
    ),
    _f(
        "mechanics.pressure_friction_coeff",
        ("mechanics", "pressure_friction"),
        "",
        0.0,
        0.5,
        default=0.0,
        doc="empirical friction torque proportional to the pressure difference, C_f times the "
        "theoretical torque V_d (p_D - p_S) / (2 pi) with V_d of Eq. 102 (Wilson's C_f "
        "term); 0: off",
    ),
    # --- chamber definition (thesis case logic, made continuous) -------------------------------
    _f(
        "chambers.l_min_mm",
        ("chambers", "l_min"),
        "mm",
        0.01,
        10.0,
        default=0.9,
        doc="throats shorter than this bound a chamber (the thesis's l_min)",
        origin="thesis",
    ),
    _f(
        "chambers.transition_mm",
        ("chambers", "transition"),
        "mm",
        0.001,
        5.0,
        default=0.2,
        doc="width over which a throat's role as a chamber boundary fades in",
    ),
    # --- numerics (not part of the physical pump) ----------------------------------------------
    _i(
        "numerics.table_points",
        ("numerics", "table_points"),
        90,
        20000,
        default=720,
        doc="points of the geometry tables per revolution",
    ),
    _i(
        "numerics.centre_distance_nodes",
        ("numerics", "centre_distance_nodes"),
        2,
        33,
        default=5,
        doc="effective centre distances at which the mesh tables are built",
    ),
    _f(
        "numerics.centre_distance_span_um",
        ("numerics", "centre_distance_span"),
        "um",
        0.0,
        2000.0,
        default=120.0,
        doc="the mesh tables cover I_w - span/4 .. I_w + span",
    ),
    _i(
        "numerics.profile_points",
        ("numerics", "profile_points"),
        8,
        400,
        default=24,
        doc="points per profile segment (root, fillet, involute, tip) of a tooth flank",
    ),
    _i(
        "numerics.steps_per_pitch",
        ("numerics", "steps_per_pitch"),
        20,
        20000,
        default=180,
        doc="implicit integration steps over one tooth pitch in the periodic solve (best a "
        "multiple of table_points / teeth, so that steps end on the tables' knots)",
    ),
    _i(
        "numerics.radau_stages",
        ("numerics", "radau_stages"),
        2,
        3,
        default=3,
        doc="stages of the Radau IIA integrator: 3 (order 5) or 2 (order 3: about a quarter "
        "faster, pressures over the pitch up to ~0.15 bar less accurate at 180 steps)",
    ),
    _f(
        "numerics.newton_tol_bar",
        ("numerics", "newton_tol"),
        "bar",
        0.0,
        10.0,
        low_open=True,
        default=1e-4,
        doc="stop the periodic Newton solve when the pitch-to-pitch mismatch is below this",
    ),
    _i(
        "numerics.newton_max_iter",
        ("numerics", "newton_max_iter"),
        1,
        200,
        default=25,
        doc="most Newton iterations of the periodic solve",
    ),
    _f(
        "numerics.coupling_tol_um",
        ("numerics", "coupling_tol"),
        "um",
        0.0,
        100.0,
        low_open=True,
        default=0.01,
        doc="stop the eccentricity fixed point when the gear centres move less than this",
    ),
    _i(
        "numerics.coupling_max_iter",
        ("numerics", "coupling_max_iter"),
        1,
        200,
        default=30,
        doc="most iterations (one pitch each) of the joint orbit and eccentricity loop",
    ),
)

FIELDS_BY_KEY: dict[str, FieldSpec] = {f.key: f for f in FIELDS}

SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(f.key.rsplit(".", 1)[0] for f in FIELDS))


def field(key: str) -> FieldSpec:
    """The spec of a dotted key; raises ``KeyError`` for an unknown key."""
    return FIELDS_BY_KEY[key]


def numeric_keys() -> tuple[str, ...]:
    """Keys whose values are differentiable numbers (candidates for calibration)."""
    return tuple(f.key for f in FIELDS if f.kind == "float" and f.differentiable)


def to_si(spec: FieldSpec, value):
    """Convert a value as written in the file to SI."""
    if spec.kind == "float":
        return float(value) * spec.scale
    return value


def from_si(spec: FieldSpec, value):
    """Convert an SI value back to the unit written in the key."""
    if spec.kind == "float":
        return value / spec.scale
    return value


def is_finite_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
