"""A pump's delivery line: its elements, mean pressures and transmission matrices.

The line is an ordered list of elements from the pump's delivery port, closed by a loading
valve that discharges to a tank. Positions run along the line from the port (m); a pipe has a
length, a lumped element (volume, orifice, valve) sits at a point.

Each element maps the pressure and flow ripple (complex amplitudes at one frequency) at its
outlet to those at its inlet, [P_in, Q_in] = T [P_out, Q_out]; the line's matrix is the product
from the port to the valve, and the valve's linearised resistance closes it. Pipes use the exact
transmission-line matrix of a uniform line with series impedance Z and shunt admittance Y per
length,

    T = [[cosh(G L), Zc sinh(G L)], [sinh(G L) / Zc, cosh(G L)]],  G = sqrt(Z Y), Zc = sqrt(Z / Y),

Y = i omega A / K (K the oil's modulus, or the effective modulus of a hose), and Z by the
pipe's friction model (:data:`FRICTION_MODELS`):

- ``"laminar"``: laminar, frequency-dependent friction (the dissipative model,
  :mod:`.bessel`), the default;
- ``"steady"``: Hagen-Poiseuille's resistance at every frequency, Z = i omega rho / A + 8 pi mu
  / A^2 (what a finely lumped line reproduces, so the time-domain reference uses it);
- ``"none"``: lossless.

Mean flows are laminar in the pipes (Hagen-Poiseuille) and turbulent through the orifices and
the valve, dp = rho / 2 (Q / (c_q A))^2, whose slope 2 dp / Q is the linearised resistance. All
in SI; fluid properties are those of the oil at the line's mean pressure and temperature.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .bessel import friction_ratio, womersley

Array = jax.Array

FRICTION_MODELS = ("laminar", "steady", "none")
ELEMENT_TYPES = ("pipe", "volume", "orifice", "valve")


class Pipe(eqx.Module):
    """A straight pipe: length and inner diameter (m); ``bulk_modulus`` (Pa) the effective
    modulus of oil and wall for a hose, or 0 for a rigid wall (the oil's own)."""

    length: Array
    diameter: Array
    bulk_modulus: Array
    friction: str = eqx.field(static=True, default="laminar")

    @property
    def area(self):
        return jnp.pi * self.diameter**2 / 4.0


class Volume(eqx.Module):
    """A lumped volume (m^3): a manifold, a block, a filter housing."""

    volume: Array


class Orifice(eqx.Module):
    """A fixed orifice: area (m^2) and discharge coefficient."""

    area: Array
    cq: Array


class Valve(eqx.Module):
    """The loading valve at the end of the line: discharge coefficient, and its area (m^2), or
    0 where the solve sets it so that the mean pressure at the line's sensor equals the
    operating point's delivery pressure (what the bench operator does)."""

    area: Array
    cq: Array


class Fluid(eqx.Module):
    """What the line needs of the oil: density (kg/m^3), bulk modulus (Pa), dynamic viscosity
    (Pa s)."""

    density: Array
    bulk_modulus: Array
    viscosity: Array


class DeliveryLine(eqx.Module):
    """The elements from the delivery port to the valve (valve excluded), the valve, the tank
    pressure (Pa gauge) and the sensor positions (m from the port); ``sensor_names`` label
    them, ``name`` and ``source`` say where the line came from.

    The numbers are plain floats: positions decide which elements lie either side of a
    sensor, so they must be concrete where a solve is traced (close over the line)."""

    elements: tuple
    valve: Valve
    tank_pressure: Array
    sensors: tuple = eqx.field(static=True)
    sensor_names: tuple = eqx.field(static=True, default=())
    name: str = eqx.field(static=True, default="")
    source: str = eqx.field(static=True, default="")

    @property
    def length(self) -> float:
        return float(sum(float(e.length) for e in self.elements if isinstance(e, Pipe)))

    def with_valve_area(self, area) -> DeliveryLine:
        return eqx.tree_at(lambda ln: ln.valve.area, self, area)

    def with_sensor(self, position: float, name: str = "") -> DeliveryLine:
        """The line with one sensor, at ``position`` (m from the port)."""
        import dataclasses

        return dataclasses.replace(self, sensors=(float(position),), sensor_names=(name,))


# --- the pieces between two positions -------------------------------------------------------


def positions(line: DeliveryLine) -> list[tuple[float, float]]:
    """(start, end) of every element (m from the port)."""
    out, x = [], 0.0
    for e in line.elements:
        end = x + (float(e.length) if isinstance(e, Pipe) else 0.0)
        out.append((x, end))
        x = end
    return out


def downstream(line: DeliveryLine, x: float) -> tuple:
    """The elements (valve excluded) between position ``x`` and the valve, a pipe that
    contains ``x`` cut there. A sensor at ``x`` reads the pressure upstream of every lumped
    element that sits at ``x``."""
    out = []
    for e, (a, b) in zip(line.elements, positions(line), strict=True):
        if isinstance(e, Pipe):
            if b <= x:
                continue
            if a < x:
                e = eqx.tree_at(lambda p: p.length, e, b - x)
        elif b < x:
            continue
        out.append(e)
    return tuple(out)


def upstream(line: DeliveryLine, x: float) -> tuple:
    """The elements between the port and position ``x`` (the complement of
    :func:`downstream`)."""
    out = []
    for e, (a, b) in zip(line.elements, positions(line), strict=True):
        if isinstance(e, Pipe):
            if a >= x:
                break
            if b > x:
                e = eqx.tree_at(lambda p: p.length, e, x - a)
        elif b >= x:
            break
        out.append(e)
    return tuple(out)


# --- mean flow ------------------------------------------------------------------------------


def mean_drop(elements, flow, fluid: Fluid):
    """Mean pressure drop (Pa) over ``elements`` at the mean flow ``flow`` (m^3/s)."""
    dp = jnp.zeros_like(jnp.asarray(flow, dtype=float))
    for e in elements:
        if isinstance(e, Pipe):
            dp = dp + 8.0 * jnp.pi * fluid.viscosity * e.length * flow / e.area**2
        elif isinstance(e, Orifice):
            dp = dp + 0.5 * fluid.density * (flow / (e.cq * e.area)) ** 2
    return dp


def valve_area(valve_drop, flow, cq, density):
    """The valve area (m^2) that passes ``flow`` at the pressure drop ``valve_drop`` (Pa): the
    orifice law, the thesis's Eq. 214 with c_q = 0.7 and rho(0)."""
    return flow / (cq * jnp.sqrt(2.0 * jnp.maximum(valve_drop, 1e-30) / density))


def valve_drop(area, flow, cq, density):
    """The valve's pressure drop (Pa) at ``flow`` through ``area``."""
    return 0.5 * density * (flow / (cq * area)) ** 2


# --- ripple ---------------------------------------------------------------------------------


def series_impedance(pipe: Pipe, omega, fluid: Fluid):
    """Z per length (Pa s / m^4) of a pipe at angular frequencies ``omega`` (> 0)."""
    a = pipe.area
    inertance = 1j * omega * fluid.density / a
    if pipe.friction == "none":
        return inertance
    if pipe.friction == "steady":
        return inertance + 8.0 * jnp.pi * fluid.viscosity / a**2
    nu = fluid.viscosity / fluid.density
    kappa = womersley(pipe.diameter / 2.0, omega, nu)
    return inertance / (1.0 - friction_ratio(kappa))


def wave_modulus(pipe: Pipe, fluid: Fluid):
    """The modulus the waves in ``pipe`` see: the hose's effective one, or the oil's."""
    return jnp.where(pipe.bulk_modulus > 0.0, pipe.bulk_modulus, fluid.bulk_modulus)


def wave_speed(pipe: Pipe, fluid: Fluid):
    """c = sqrt(K / rho) (m/s), K as :func:`wave_modulus`."""
    return jnp.sqrt(wave_modulus(pipe, fluid) / fluid.density)


def characteristic(pipe: Pipe, omega, fluid: Fluid):
    """(propagation constant G (1/m), characteristic impedance Zc (Pa s/m^3)) per frequency."""
    z = series_impedance(pipe, omega, fluid)
    y = 1j * omega * pipe.area / wave_modulus(pipe, fluid)
    g = jnp.sqrt(z * y)
    g = jnp.where(jnp.real(g) < 0.0, -g, g)
    return g, z / g


def element_matrix(e, omega, fluid: Fluid, flow):
    """T (..., 2, 2) of one element at ``omega``, linearised at the mean ``flow``."""
    one = jnp.ones_like(omega, dtype=jnp.complex128)
    zero = jnp.zeros_like(one)
    if isinstance(e, Pipe):
        g, zc = characteristic(e, omega, fluid)
        ch, sh = jnp.cosh(g * e.length), jnp.sinh(g * e.length)
        rows = ((ch, zc * sh), (sh / zc, ch))
    elif isinstance(e, Volume):
        rows = ((one, zero), (1j * omega * e.volume / fluid.bulk_modulus, one))
    elif isinstance(e, Orifice):
        r = fluid.density * flow / (e.cq * e.area) ** 2
        rows = ((one, r * one), (zero, one))
    else:
        raise TypeError(f"not a line element: {type(e).__name__}")
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def chain_matrix(elements, omega, fluid: Fluid, flow):
    """The product of the elements' matrices, from the first to the last."""
    t = jnp.broadcast_to(jnp.eye(2, dtype=jnp.complex128), jnp.shape(omega) + (2, 2))
    for e in elements:
        t = t @ element_matrix(e, omega, fluid, flow)
    return t


def valve_resistance(valve_drop_pa, flow):
    """The valve's linearised resistance 2 dp / Q (Pa s/m^3)."""
    return 2.0 * valve_drop_pa / flow


def end_vector(elements, omega, fluid: Fluid, flow, r_end):
    """[P, Q] at the start of ``elements`` per unit flow into the end resistance ``r_end``."""
    t = chain_matrix(elements, omega, fluid, flow)
    return t[..., :, 0] * r_end + t[..., :, 1]


def input_impedance(elements, omega, fluid: Fluid, flow, r_end):
    """Z = P / Q at the start of ``elements`` closed by the resistance ``r_end``."""
    v = end_vector(elements, omega, fluid, flow, r_end)
    return v[..., 0] / v[..., 1]


def first_pipe(line: DeliveryLine) -> Pipe | None:
    for e in line.elements:
        if isinstance(e, Pipe):
            return e
    return None


def describe(line: DeliveryLine) -> list[dict]:
    """The line in engineering units, element by element (for reports)."""
    out = []
    for e, (a, _) in zip(line.elements, positions(line), strict=True):
        d = {"type": type(e).__name__.lower(), "position_mm": a * 1e3}
        if isinstance(e, Pipe):
            d.update(
                length_mm=float(e.length) * 1e3,
                inner_diameter_mm=float(e.diameter) * 1e3,
                friction=e.friction,
            )
            if float(e.bulk_modulus) > 0.0:
                d["bulk_modulus_bar"] = float(e.bulk_modulus) / 1e5
        elif isinstance(e, Volume):
            d["volume_cc"] = float(e.volume) * 1e6
        elif isinstance(e, Orifice):
            d.update(area_mm2=float(e.area) * 1e6, cq=float(e.cq))
        out.append(d)
    out.append(
        {
            "type": "valve",
            "position_mm": line.length * 1e3,
            "cq": float(line.valve.cq),
            "area_mm2": float(line.valve.area) * 1e6 if float(line.valve.area) > 0 else None,
        }
    )
    return out


def as_array(x):
    return jnp.asarray(np.asarray(x, dtype=float))
