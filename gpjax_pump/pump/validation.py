"""Physical consistency of a pump: the checks a schema range cannot express.

The schema bounds each key on its own; here the keys are checked together, from the closed-form
gear relations of :mod:`gpjax_pump.pump.involute`: gears that interfere, a pointed tooth, a
tool rounding that does not fit the rack, a tip that hits the other gear's root, a contact ratio
below one, housing walls that end inside the mesh or do not seal, grooves that cannot reach the
mesh, a shaft that cuts the teeth. Each error names the key most responsible and what would be
allowed; questionable but usable choices come back as warnings.

Positive clearances are schema ranges (``housing.tip_clearance_mm`` and
``bearings.radial_clearance_mm`` are open at 0, so the bore always clears the tip circle); the one
the schema leaves closed, ``lateral_gap.height_mm``, is checked here, and so is the bearings'
clearance ratio C/R against :data:`CLEARANCE_RATIO`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable

from .. import units as u
from . import involute as inv
from . import schema
from .bore import check_profile
from .errors import PumpFileError, problem
from .model import Pump, get_value

__all__ = ["CLEARANCE_RATIO", "PumpSummary", "summarize", "tip_radius_of", "validate", "wall_arc"]

# Radial clearance over journal radius, C/R. Hydrodynamic journal bearings are made with
# 0.0005-0.005; the band is wider so that unusual but real designs (and a calibration
# exploring around them) still load, while a clearance the size of the shaft, for which the
# thin-film Reynolds models mean nothing, is refused.
CLEARANCE_RATIO = (1e-4, 0.02)


@dataclasses.dataclass(frozen=True)
class PumpSummary:
    """Closed-form quantities of a pump, Python floats in SI (m, rad, m^3 per revolution).

    ``nan`` marks a quantity that does not exist for this geometry (e.g. the working pressure
    angle when the centre distance is below the base-circle diameter).
    """

    teeth: int
    module: float
    pressure_angle: float
    profile_shift: float
    width: float
    centre_distance: float
    cutting_pitch_radius: float
    base_radius: float
    tip_radius: float
    root_radius: float
    working_pitch_radius: float
    working_pressure_angle: float
    zero_backlash_shift: float
    backlash: float
    normal_backlash: float
    tip_land: float
    tip_root_clearance: float
    contact_ratio: float
    tool_tip_radius: float
    tool_tip_radius_max: float
    bore_radius: float
    bore_intersection_angle: float
    tip_intersection_angle: float
    tip_chord_half: float
    wall_arc: float
    pitch_angle: float
    displacement: float
    flow_irregularity: float
    bearing_l_over_d: float


def _f(x) -> float:
    return float(x)


def _acos(x: float) -> float:
    return math.acos(x) if -1.0 <= x <= 1.0 else math.nan


def summarize(pump: Pump) -> PumpSummary:
    """Closed-form gear, housing and bearing quantities of ``pump`` (see :class:`PumpSummary`)."""
    g, t, h, b = pump.gears, pump.tool, pump.housing, pump.bearings
    z = g.teeth
    m, alpha, x = _f(g.module), _f(g.pressure_angle), _f(g.profile_shift)
    iw, width = _f(g.centre_distance), _f(g.width)
    rp0 = _f(inv.cutting_pitch_radius(m, z))
    rb = _f(inv.base_radius(m, z, alpha))
    ra = _f(inv.tip_radius(m, z, x, _f(t.dedendum_coeff)))
    rr = _f(inv.root_radius(m, z, x, _f(t.addendum_coeff)))
    meshes = iw > 2.0 * rb
    aw = _f(inv.working_pressure_angle(iw, m, z, alpha)) if meshes else math.nan
    x0 = _f(inv.zero_backlash_shift(iw, m, z, alpha)) if meshes else math.nan
    backlash = _f(inv.circumferential_backlash(iw, m, z, alpha, x))
    normal = backlash * math.cos(aw) if meshes else math.nan
    tip_land = _f(inv.tooth_thickness(ra, m, z, alpha, x)) if ra > rb else math.nan
    eps = _f(inv.contact_ratio(iw, m, z, alpha, ra)) if (meshes and ra > rb) else math.nan
    r_bore = ra + _f(h.tip_clearance)
    displacement = _f(inv.displacement_closed_form(iw, m, z, alpha, ra, width))
    irregularity = _f(inv.flow_irregularity_closed_form(iw, m, z, alpha, ra))
    return PumpSummary(
        teeth=z,
        module=m,
        pressure_angle=alpha,
        profile_shift=x,
        width=width,
        centre_distance=iw,
        cutting_pitch_radius=rp0,
        base_radius=rb,
        tip_radius=ra,
        root_radius=rr,
        working_pitch_radius=0.5 * iw,
        working_pressure_angle=aw,
        zero_backlash_shift=x0,
        backlash=backlash,
        normal_backlash=normal,
        tip_land=tip_land,
        tip_root_clearance=iw - ra - rr,
        contact_ratio=eps,
        tool_tip_radius=_f(t.tip_radius_coeff) * m,
        tool_tip_radius_max=_f(inv.rack_tip_radius_max(m, alpha, _f(t.addendum_coeff))),
        bore_radius=r_bore,
        bore_intersection_angle=_acos(0.5 * iw / r_bore),
        tip_intersection_angle=_acos(0.5 * iw / ra),
        tip_chord_half=math.sqrt(ra**2 - (0.5 * iw) ** 2) if ra > 0.5 * iw else 0.0,
        wall_arc=2.0 * math.pi - _f(h.delivery_wall_end) - _f(h.suction_wall_end),
        pitch_angle=2.0 * math.pi / z,
        displacement=displacement,
        flow_irregularity=irregularity,
        bearing_l_over_d=_f(b.length) / _f(b.journal_diameter),
    )


def tip_radius_of(pump: Pump) -> float:
    """The gears' tip radius r_a (m), from the closed form."""
    g = pump.gears
    return _f(inv.tip_radius(g.module, g.teeth, g.profile_shift, pump.tool.dedendum_coeff))


def wall_arc(pump: Pump) -> float:
    """The angle each bore wall spans about its centre, from suction to delivery (rad)."""
    h = pump.housing
    return 2.0 * math.pi - _f(h.delivery_wall_end) - _f(h.suction_wall_end)


def _bisect(f: Callable[[float], float], lo: float, hi: float, iterations: int = 60) -> float:
    """A root of ``f`` in [lo, hi] where ``f`` changes sign (nan if it does not)."""
    flo, fhi = f(lo), f(hi)
    if not (math.isfinite(flo) and math.isfinite(fhi)) or flo * fhi > 0:
        return math.nan
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        fmid = f(mid)
        if (fmid > 0) == (flo > 0):
            lo, flo = mid, fmid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _mm(x: float) -> str:
    return f"{x / u.MM:.4g} mm"


def _deg(x: float) -> str:
    return f"{x / u.DEG:.4g} deg"


def _pick(changed: Iterable[str], candidates: tuple[str, ...]) -> str:
    """The candidate key the user changed, when exactly one was; otherwise the first."""
    hit = [k for k in candidates if k in changed]
    return hit[0] if len(hit) == 1 else candidates[0]


def _check_ranges(pump: Pump) -> None:
    """Finite and in range: a pump built in code (a calibration result) skipped the loader."""
    problems = []
    for spec in schema.FIELDS:
        if spec.kind not in ("float", "int"):
            continue
        value = get_value(pump, spec.key)
        if not math.isfinite(value):
            problems.append(problem(spec.key, value, "not a finite number", spec.allowed()))
        elif spec.choices is not None:
            if value not in spec.choices:
                problems.append(problem(spec.key, value, "not one of the choices", spec.allowed()))
        elif not spec.in_range(value):
            problems.append(problem(spec.key, value, "out of range", spec.allowed()))
    if problems:
        raise PumpFileError.collect(problems)


def validate(pump: Pump, *, changed: Iterable[str] = ()) -> list[str]:
    """Check that ``pump`` is physically consistent; return warnings, raise on errors.

    Args:
        pump: the pump; its numbers are first checked to be finite and in their schema
            ranges (the loader has done so already, a pump built in code may not have).
        changed: dotted keys the user just overrode (``--set``); where two keys share the
            blame for a problem (backlash: centre distance or profile shift), the one changed
            is named.

    Returns:
        Warnings, one line each naming its key (e.g. a bearing model outside its L/D range).

    Raises:
        PumpFileError: every problem found, one line each, naming the key most responsible and
            what would be allowed.
    """
    changed = set(changed)
    _check_ranges(pump)
    if pump.housing.bore_profile is not None:
        check_profile(pump.housing.bore_profile, arc=wall_arc(pump), tip_radius=tip_radius_of(pump))
    s = summarize(pump)
    t, h, b, lat = pump.tool, pump.housing, pump.bearings, pump.lateral_gap
    z, m, alpha, x = s.teeth, s.module, s.pressure_angle, s.profile_shift
    dd, ad = float(t.dedendum_coeff), float(t.addendum_coeff)
    errors: list[PumpFileError] = []
    warns: list[str] = []

    def err(key: str, reason: str, allowed: str) -> None:
        errors.append(problem(key, get_value(pump, key), reason, allowed))

    def warn(key: str, reason: str) -> None:
        warns.append(f"{key} = {get_value(pump, key):g}: {reason}")

    # --- the tooth itself --------------------------------------------------------------------
    if s.root_radius <= 0.0:
        key = _pick(changed, ("gears.profile_shift", "tool.addendum_coeff"))
        err(
            key,
            f"the root radius is {_mm(s.root_radius)}",
            "a shift and tool addendum that "
            f"leave a positive root radius (here x > {ad - 0.5 * z:.3g})",
        )
    if s.tip_radius <= s.base_radius:
        key = _pick(changed, ("gears.profile_shift", "tool.dedendum_coeff"))
        err(
            key,
            f"the tip circle ({_mm(s.tip_radius)}) lies inside the base circle "
            f"({_mm(s.base_radius)}): the teeth have no involute flank",
            "a larger shift or tool dedendum",
        )
    elif s.tip_land <= 0.0:
        key = _pick(changed, ("gears.profile_shift", "tool.dedendum_coeff"))

        def land(xx, ddc):
            ra = float(inv.tip_radius(m, z, xx, ddc))
            return float(inv.tooth_thickness(ra, m, z, alpha, xx))

        if key == "gears.profile_shift":
            limit = _bisect(lambda xx: land(xx, dd), -1.0, x)
            what = f"x < {limit:.3g}" if math.isfinite(limit) else "a smaller shift"
        else:
            limit = _bisect(lambda ddc: land(x, ddc), 0.0, dd)
            what = f"dd_c < {limit:.3g}" if math.isfinite(limit) else "a smaller tool dedendum"
        err(
            key,
            f"the tooth tip is pointed (tip land {s.tip_land / u.MM:.3g} mm)",
            f"a value that leaves a positive tip land (here {what})",
        )
    elif s.tip_land < 0.2 * m:
        warn(
            "gears.profile_shift",
            f"the tip land is only {_mm(s.tip_land)} (< 0.2 m): "
            "a short tip gap that seals poorly and a fragile tooth tip",
        )

    half_tip = 0.25 * math.pi * m - ad * m * math.tan(alpha)
    if half_tip <= 0.0:
        err(
            "tool.addendum_coeff",
            "the rack tooth is pointed: its addendum is too long for its pressure angle",
            f"ad_c < {0.25 * math.pi / math.tan(alpha):.3g}",
        )
    elif s.tool_tip_radius > s.tool_tip_radius_max:
        err(
            "tool.tip_radius_coeff",
            f"the tool tip rounding ({_mm(s.tool_tip_radius)}) does "
            f"not fit the rack tooth (largest {_mm(s.tool_tip_radius_max)})",
            f"r_u / m <= {s.tool_tip_radius_max / m:.4g}",
        )

    # Undercut: the rack's straight flank must end above the base circle (ISO 21771 form).
    x_undercut = (
        ad - float(t.tip_radius_coeff) * (1.0 - math.sin(alpha)) - 0.5 * z * math.sin(alpha) ** 2
    )
    if x < x_undercut and s.root_radius > 0:
        warn(
            "gears.profile_shift",
            f"the teeth are undercut (no undercut for x >= "
            f"{x_undercut:.3g}); the involute starts late and the tooth root is weak",
        )

    # --- the pair at the nominal centre distance -----------------------------------------------
    iw = s.centre_distance
    if iw <= 2.0 * s.base_radius:
        key = _pick(
            changed,
            (
                "gears.centre_distance_mm",
                "gears.teeth",
                "gears.module_mm",
                "gears.pressure_angle_deg",
            ),
        )
        err(
            key,
            f"the centre distance is not larger than the base-circle "
            f"diameter {_mm(2 * s.base_radius)}: the involutes cannot mesh",
            f"I_w > {_mm(2 * s.base_radius)}",
        )
    else:
        if s.backlash < 0.0:
            key = _pick(changed, ("gears.centre_distance_mm", "gears.profile_shift"))
            # The centre distance at which this shift meshes without backlash (Eq. 17 inverted).
            a0 = float(inv.inv_inverse(float(inv.inv(alpha)) + 2.0 * x * math.tan(alpha) / z))
            i0 = 2.0 * s.base_radius / math.cos(a0)
            head = (
                f"the teeth interfere at the nominal centre distance (circumferential "
                f"backlash {s.backlash / u.MM:.3g} mm)"
            )
            if key == "gears.centre_distance_mm":
                err(
                    key,
                    head,
                    f"I_w >= {i0 / u.MM:.4g} mm for x = {x:g}, or a profile shift "
                    f"x <= {s.zero_backlash_shift:.4g} at this centre distance",
                )
            else:
                err(
                    key,
                    head,
                    f"x <= {s.zero_backlash_shift:.4g} (zero backlash at I_w = "
                    f"{iw / u.MM:g} mm), or I_w >= {i0 / u.MM:.4g} mm",
                )
        elif s.backlash > 0.1 * m:
            warn(
                "gears.centre_distance_mm",
                f"a large circumferential backlash "
                f"({_mm(s.backlash)}, > 0.1 m): a wide flank gap on the free flank",
            )

        if s.tip_root_clearance <= 0.0:
            key = _pick(
                changed,
                (
                    "gears.centre_distance_mm",
                    "gears.profile_shift",
                    "tool.dedendum_coeff",
                    "tool.addendum_coeff",
                ),
            )
            # r_a + r_root = 2 R_p0 + (dd_c - ad_c + 2 x) m must stay below I_w.
            slack = (iw - 2.0 * s.cutting_pitch_radius) / m
            allowed = {
                "gears.centre_distance_mm": f"I_w > {_mm(s.tip_radius + s.root_radius)}",
                "gears.profile_shift": f"x < {0.5 * (slack - dd + ad):.4g} at I_w = {_mm(iw)}",
                "tool.dedendum_coeff": f"dd_c < {slack - 2.0 * x + ad:.4g}",
                "tool.addendum_coeff": f"ad_c > {dd + 2.0 * x - slack:.4g}",
            }[key]
            err(
                key,
                f"the tip of one gear hits the root of the other "
                f"(r_a + r_root = {_mm(s.tip_radius + s.root_radius)} >= I_w)",
                allowed,
            )
        if math.isfinite(s.contact_ratio) and s.contact_ratio < 1.0:

            def eps(i):
                return float(inv.contact_ratio(i, m, z, alpha, s.tip_radius)) - 1.0

            lo = max(2.0 * s.base_radius * (1 + 1e-12), s.tip_radius + s.root_radius)
            i_max = _bisect(eps, lo, iw)
            allowed = (
                f"I_w <= {i_max / u.MM:.4g} mm (contact ratio >= 1)"
                if math.isfinite(i_max)
                else "a centre distance with contact ratio >= 1 (none fits these gears)"
            )
            key = _pick(
                changed, ("gears.centre_distance_mm", "gears.profile_shift", "tool.dedendum_coeff")
            )
            if key != "gears.centre_distance_mm":
                allowed = "a larger tip radius (shift or tool dedendum), or " + allowed
            err(
                key,
                f"the contact ratio is {s.contact_ratio:.3f} < 1: "
                "the next pair of teeth is not in contact before the last one leaves",
                allowed,
            )
        elif math.isfinite(s.contact_ratio) and s.contact_ratio >= 2.0:
            warn(
                "gears.centre_distance_mm",
                f"contact ratio {s.contact_ratio:.3f} >= 2: the "
                "closed-form displacement and the single trapped volume assume 1 <= eps < 2",
            )

    # --- housing ------------------------------------------------------------------------------
    theta = s.bore_intersection_angle
    if math.isfinite(theta):
        for key, end in (
            ("housing.delivery_wall_end_deg", float(h.delivery_wall_end)),
            ("housing.suction_wall_end_deg", float(h.suction_wall_end)),
        ):
            if end <= theta:
                err(
                    key,
                    f"the wall would end inside the mesh: the two bores (radius "
                    f"{_mm(s.bore_radius)}) intersect {_deg(theta)} from the line of centres "
                    f"(tip circles: {_deg(s.tip_intersection_angle)})",
                    f"more than {_deg(theta)}",
                )
    if s.wall_arc < s.pitch_angle:
        ends = {
            "housing.delivery_wall_end_deg": float(h.delivery_wall_end),
            "housing.suction_wall_end_deg": float(h.suction_wall_end),
        }
        key = _pick(changed, tuple(sorted(ends, key=lambda k: -ends[k])))
        err(
            key,
            f"the bore wall covers {_deg(s.wall_arc)} around the outside, less than one "
            f"tooth pitch ({_deg(s.pitch_angle)}): suction and delivery connect past the tips",
            f"delivery + suction wall ends <= {_deg(2 * math.pi - s.pitch_angle)}",
        )

    # --- relief grooves -----------------------------------------------------------------------
    grooves = {
        "delivery": pump.grooves.delivery,
        "suction": pump.grooves.suction,
    }
    present = {k: float(v.width) > 0 and float(v.depth) > 0 for k, v in grooves.items()}
    for side, groove in grooves.items():
        if present[side] and float(groove.distance) >= s.tip_chord_half:
            err(
                f"grooves.{side}.distance_mm",
                f"the groove edge lies beyond the chord of the "
                f"two tip circles (half-length {_mm(s.tip_chord_half)}): the groove never "
                "reaches the mesh",
                f"less than {_mm(s.tip_chord_half)}",
            )
    if all(present.values()):
        dd_ = float(grooves["delivery"].distance)
        ds_ = float(grooves["suction"].distance)
        if dd_ + ds_ <= 0.0:
            key = "grooves.delivery.distance_mm" if dd_ <= ds_ else "grooves.suction.distance_mm"
            key = _pick(
                changed, (key, "grooves.delivery.distance_mm", "grooves.suction.distance_mm")
            )
            err(
                key,
                f"the delivery and suction grooves overlap across the line of centres "
                f"(edges at {_mm(dd_)} and {_mm(ds_)}): delivery is short-circuited to suction",
                "delivery + suction distances > 0 mm",
            )

    # --- lateral gap, drain, bearings -----------------------------------------------------------
    if float(lat.height) <= 0.0:
        err(
            "lateral_gap.height_mm",
            "a closed lateral gap has infinite viscous friction",
            "a positive height",
        )
    r_journal = 0.5 * float(b.journal_diameter)
    if 2.0 * r_journal >= 2.0 * s.root_radius:
        err(
            "bearings.journal_diameter_mm",
            f"the shaft would cut the teeth (root diameter {_mm(2 * s.root_radius)})",
            f"less than {_mm(2 * s.root_radius)}",
        )
    ratio = float(b.radial_clearance) / r_journal
    if not CLEARANCE_RATIO[0] <= ratio <= CLEARANCE_RATIO[1]:
        lo, hi = CLEARANCE_RATIO
        err(
            "bearings.radial_clearance_mm",
            f"clearance ratio C/R = {ratio:.3g} with a journal radius of {_mm(r_journal)}: "
            "no journal bearing is made so " + ("tight" if ratio < lo else "loose"),
            f"C/R in [{lo:g}, {hi:g}], i.e. {_mm(lo * r_journal)} to {_mm(hi * r_journal)}",
        )
    r_hole = float(lat.drain_inner_radius)
    if r_hole >= s.root_radius:
        err(
            "lateral_gap.drain_inner_radius_mm",
            f"the drain relief reaches the root circle "
            f"({_mm(s.root_radius)}): no lateral land is left under the teeth",
            f"less than {_mm(s.root_radius)}",
        )
    elif r_hole <= r_journal:
        err(
            "lateral_gap.drain_inner_radius_mm",
            f"the drain relief is inside the journal (radius {_mm(r_journal)})",
            f"more than {_mm(r_journal)}",
        )
    ld = s.bearing_l_over_d
    if b.model == "short" and ld > 1.0:
        warn(
            "bearings.length_mm",
            f"L/D = {ld:.3g} > 1 with bearings.model = 'short': the "
            "short (Ocvirk) solution overestimates the load capacity of long bearings; "
            "consider 'long'",
        )
    elif b.model == "long" and ld < 1.0:
        warn(
            "bearings.length_mm",
            f"L/D = {ld:.3g} < 1 with bearings.model = 'long': the "
            "long (Sommerfeld) solution overestimates the load capacity of short bearings; "
            "consider 'short'",
        )

    if errors:
        raise PumpFileError.collect(errors)
    return warns
