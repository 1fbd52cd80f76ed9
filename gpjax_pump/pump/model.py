"""A pump as data: frozen ``equinox`` Modules holding every parameter in SI.

The Modules are pytrees, so a whole :class:`Pump` passes through ``jit``, ``grad`` and ``vmap``.
Numbers that a gradient may flow through are arrays; structure (tooth count, model choices, grid
sizes) is static, so changing it recompiles instead of silently tracing. The file format and the
units live in :mod:`gpjax_pump.pump.schema`; this module only knows SI.

Build a pump with :func:`gpjax_pump.load_pump` (validates a file or a named reference pump) or,
from already-validated values, :func:`build_pump`.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp

from . import schema
from .bore import BoreProfile

Array = jax.Array


def _arr(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


class Gears(eqx.Module):
    """Two identical involute spur gears cut by the same rack (thesis §2.2.1)."""

    teeth: int = eqx.field(static=True)
    module: Array
    pressure_angle: Array
    profile_shift: Array
    width: Array
    centre_distance: Array


class Tool(eqx.Module):
    """The rack cutter, as multiples of the module (thesis Fig. 4)."""

    addendum_coeff: Array
    dedendum_coeff: Array
    tip_radius_coeff: Array


class Housing(eqx.Module):
    """The bores around each gear, ending at the delivery and suction ports.

    ``delivery_wall_end`` and ``suction_wall_end`` are angles from the line of centres, measured
    at each bore centre, where the wall stops (P_D1/P_D2 and P_S1/P_S2 of the thesis's Fig. 26);
    both gears are mirror images about the line between the ports.

    The bores are circles of radius r_a + ``tip_clearance`` unless ``bore_profile`` holds a
    radius table per gear (a worn or measured housing, :class:`~gpjax_pump.pump.bore.
    BoreProfile`); ``tip_clearance`` is then the clearance of the housing as machined, the
    reference its wear is measured from. ``bore_profile_file`` is the file name as the pump
    file writes it (empty for none): a record, not an input of any computation.
    """

    tip_clearance: Array
    bushing_gap: Array
    delivery_wall_end: Array
    suction_wall_end: Array
    bore_profile_file: str = eqx.field(static=True, default="")
    bore_profile: BoreProfile | None = None


class Bearings(eqx.Module):
    """Four identical hydrodynamic journal bearings, two per gear (thesis §3.5, §4)."""

    journal_diameter: Array
    length: Array
    radial_clearance: Array
    model: str = eqx.field(static=True)
    film: str = eqx.field(static=True)
    finite_length_correction: bool = eqx.field(static=True)


class LateralGap(eqx.Module):
    """Gear-face to bushing clearance and the leakage paths it forms (thesis §2.6.2-2.6.4)."""

    height: Array
    drain_inner_radius: Array
    drain_width_factor: Array
    sd_width: Array
    sd_length: Array


class Orifice(eqx.Module):
    """Laminar-turbulent orifice law parameters (Eq. 69-71)."""

    cq_max: Array
    lambda_crit: Array


class Flank(eqx.Module):
    """Tooth-flank leakage in the mesh (thesis §2.6.5)."""

    formulation: int = eqx.field(static=True)
    cq_max: Array
    lambda_crit: Array
    laminar_max_height: Array


class Tip(eqx.Module):
    """Thesis rules for the tip gap: closure threshold and length floor (§2.6.1)."""

    closed_below: Array
    min_length_fraction: Array


class Leakage(eqx.Module):
    radial: Orifice
    grooves: Orifice
    ports: Orifice
    mesh: Orifice
    flank: Flank
    tip: Tip


class Groove(eqx.Module):
    """A rectangular relief groove on the bushing face (thesis §2.5, our parametrisation).

    Its edge is a line parallel to the line of centres at ``distance`` from it, toward its port;
    it is ``width`` long along the line of centres, centred on the pitch point, and ``depth``
    deep. A chamber connects to the port through the overlap of its footprint with the groove,
    limited by the groove's cross-section ``width * depth``.
    """

    distance: Array
    width: Array
    depth: Array


class Grooves(eqx.Module):
    delivery: Groove
    suction: Groove
    faces: int = eqx.field(static=True)


class Ports(eqx.Module):
    suction_diameter: Array
    suction_length: Array
    delivery_diameter: Array
    delivery_length: Array


class Volumes(eqx.Module):
    delivery_extra: Array
    suction_extra: Array


class FluidSpec(eqx.Module):
    """Which oil, and its entrained air (the property laws are in :mod:`gpjax_pump.fluid`)."""

    name: str = eqx.field(static=True)
    air_content: Array
    polytropic_index: Array


class Mechanics(eqx.Module):
    sliding_velocity: str = eqx.field(static=True)
    rolling_velocity: str = eqx.field(static=True)
    youngs_modulus: Array
    poisson_ratio: Array
    coulomb_torque: Array  # empirical T_c (N m), default 0
    pressure_friction: Array  # empirical C_f (of the theoretical torque), default 0


class Chambers(eqx.Module):
    """How throats between the gears bound the chambers (the thesis's l_min, made smooth)."""

    l_min: Array
    transition: Array


class Numerics(eqx.Module):
    """Resolution and tolerances: how we compute, kept apart from the physical pump."""

    table_points: int = eqx.field(static=True)
    centre_distance_nodes: int = eqx.field(static=True)
    centre_distance_span: float = eqx.field(static=True)
    profile_points: int = eqx.field(static=True)
    steps_per_pitch: int = eqx.field(static=True)
    radau_stages: int = eqx.field(static=True)
    newton_tol: float = eqx.field(static=True)
    newton_max_iter: int = eqx.field(static=True)
    coupling_tol: float = eqx.field(static=True)
    coupling_max_iter: int = eqx.field(static=True)


class Pump(eqx.Module):
    """A complete external gear pump, in SI. See :mod:`gpjax_pump.pump.schema` for the keys."""

    name: str = eqx.field(static=True)
    description: str = eqx.field(static=True)
    nominal_displacement: Array  # m^3; 0 where the pump file states none
    gears: Gears
    tool: Tool
    housing: Housing
    bearings: Bearings
    lateral_gap: LateralGap
    leakage: Leakage
    grooves: Grooves
    ports: Ports
    volumes: Volumes
    fluid: FluidSpec
    mechanics: Mechanics
    chambers: Chambers
    numerics: Numerics


_NESTED = {
    ("leakage",): Leakage,
    ("leakage", "radial"): Orifice,
    ("leakage", "grooves"): Orifice,
    ("leakage", "ports"): Orifice,
    ("leakage", "mesh"): Orifice,
    ("leakage", "flank"): Flank,
    ("leakage", "tip"): Tip,
    ("grooves",): Grooves,
    ("grooves", "delivery"): Groove,
    ("grooves", "suction"): Groove,
    ("gears",): Gears,
    ("tool",): Tool,
    ("housing",): Housing,
    ("bearings",): Bearings,
    ("lateral_gap",): LateralGap,
    ("ports",): Ports,
    ("volumes",): Volumes,
    ("fluid",): FluidSpec,
    ("mechanics",): Mechanics,
    ("chambers",): Chambers,
    ("numerics",): Numerics,
}


def build_pump(values: dict[str, object], bore_profile: BoreProfile | None = None) -> Pump:
    """Build a :class:`Pump` from dotted keys with values in file units.

    ``values`` must already be validated (types and ranges); absent keys take the schema
    default. Floats become float64 arrays in SI, except numerics, which stay static Python
    numbers (in SI too). ``bore_profile``: the table that ``housing.bore_profile_file`` names,
    already read (the loader reads it relative to the pump file).
    """
    tree: dict = {}
    for spec in schema.FIELDS:
        value = values.get(spec.key, spec.default)
        if value is None:
            raise KeyError(f"missing required key {spec.key!r}")
        si = schema.to_si(spec, value)
        if spec.kind == "float" and spec.path[0] != "numerics":
            si = _arr(si)
        elif spec.kind == "int":
            si = int(si)
        node = tree
        for part in spec.path[:-1]:
            node = node.setdefault(part, {})
        node[spec.path[-1]] = si

    def make(path: tuple[str, ...], node: dict):
        cls = _NESTED[path]
        kwargs = {k: (make(path + (k,), v) if isinstance(v, dict) else v) for k, v in node.items()}
        return cls(**kwargs)

    sections = {k: make((k,), v) for k, v in tree.items() if isinstance(v, dict)}
    if bore_profile is not None:
        profile = BoreProfile(theta=_arr(bore_profile.theta), radius=_arr(bore_profile.radius))
        sections["housing"] = dataclasses.replace(sections["housing"], bore_profile=profile)
    return Pump(
        name=tree["name"],
        description=tree["description"],
        nominal_displacement=tree["nominal_displacement"],
        **sections,
    )


def get_si(pump: Pump, key: str):
    """The SI value stored for a dotted key."""
    node = pump
    for part in schema.field(key).path:
        node = getattr(node, part)
    return node


def get_value(pump: Pump, key: str):
    """The value of a dotted key in the unit written in the key (as a file would hold it)."""
    spec = schema.field(key)
    value = get_si(pump, key)
    if spec.kind == "float":
        return float(value) / spec.scale
    return value


def set_si(pump: Pump, key: str, value) -> Pump:
    """A copy of ``pump`` with one numeric key replaced by an SI value (traceable)."""
    spec = schema.field(key)
    if not (spec.kind == "float" and spec.differentiable):
        raise TypeError(f"{key!r} is not a differentiable number; rebuild the pump to change it")

    def where(p):
        node = p
        for part in spec.path:
            node = getattr(node, part)
        return node

    return eqx.tree_at(where, pump, jnp.asarray(value, dtype=jnp.float64))


def to_values(pump: Pump) -> dict[str, object]:
    """Dotted keys with values in file units: the inverse of :func:`build_pump`."""
    return {spec.key: get_value(pump, spec.key) for spec in schema.FIELDS}


def anonymous(pump: Pump) -> Pump:
    """The same pump without its name and description.

    Jitted functions take pumps as arguments, and static fields are part of their compilation
    key; stripping the metadata (and the bore profile's file name, whose table is an array
    leaf) lets two pumps that differ only in name or parameter values share one compiled
    function.
    """
    housing = dataclasses.replace(pump.housing, bore_profile_file="")
    return dataclasses.replace(pump, name="", description="", housing=housing)


def with_bore_profile(pump: Pump, profile: BoreProfile | None, file: str = "") -> Pump:
    """A copy of ``pump`` whose housing has the bore ``profile`` (None: the circular bores),
    recorded as read from ``file``."""
    if profile is not None:
        profile = BoreProfile(theta=_arr(profile.theta), radius=_arr(profile.radius))
    housing = dataclasses.replace(pump.housing, bore_profile=profile, bore_profile_file=file)
    return dataclasses.replace(pump, housing=housing)
