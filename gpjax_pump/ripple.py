"""Pressure ripple in a delivery line: the pump's ISO 10767-1 characteristics and the line solve.

One ripple point, :func:`solve_ripple`, reads left to right:

1. the mean: the coupled steady state (:func:`gpjax_pump.solver.solve`) with the pump's port at
   the mean pressure the line puts there. The valve's area is set so that the mean pressure at
   the sensor equals the operating point's delivery pressure (what the bench operator does;
   the thesis's Eq. 214), or, where the line file gives the area, follows from it;
2. the pump as a source, linearised about that orbit (:mod:`.hydraulics.ripple`): the Norton
   source flow ripple Q_s and the harmonic transfer matrix H, whose diagonal is the source
   impedance Z_s;
3. the line per harmonic (:mod:`.line.elements`): its input impedance Z_L, linearised at the
   mean flow, and the transfer from the port to the sensor;
4. the coupled harmonics: P = Z_L Q at the port and Q = Q_s + H P, one linear solve of
   2 x orders unknowns, which keeps H's coupling between harmonics. The Norton prediction
   P = Q_s Z_s Z_L / (Z_s + Z_L) is the same with H's diagonal only; ISO 10767-1's anechoic
   ripple is it with Z_L the first pipe's characteristic impedance, the blocked ripple
   Q_s Z_s.

Why the frequency domain: the ripple is a few bar against a mean of tens to hundreds, so the
pump is linear about its orbit, and a pipe is then exactly its transmission-line matrix (with
frequency-dependent laminar friction), which no time-domain lumping reaches without many
segments. The pump keeps its 2z + 2 states; the line adds no state. The mean's interaction with
the ripple (its second-order effect on the mean flow) is left out. Time histories come from the
harmonics (:func:`time_history`); the tests compare with a time-domain integration of the pump
and a finely lumped line (``experiments/ripple_time_domain.py``).

Pressures are gauge. Complex amplitudes X_k mean X(t) = Re(X_k exp(i k z omega t)).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import coupling as cp
from . import units as u
from .hydraulics import ripple as hr
from .hydraulics.model import OperatingPoint, hydraulics
from .line import elements as le
from .line.elements import DeliveryLine, Fluid

Array = jax.Array

__all__ = [
    "RIPPLE_MESSAGES",
    "RippleResult",
    "check_reachable",
    "coupled_harmonics",
    "MeasuredHarmonics",
    "line_fluid",
    "measured_harmonics",
    "norton_ripple",
    "ripple_to_engineering",
    "port_operating_point",
    "ripple_from_steady",
    "solve_ripple",
    "time_history",
]

# Result codes beyond the coupled solve's (:data:`gpjax_pump.solver.RESULT_MESSAGES`).
VALVE_UNREACHABLE = 21
LINE_NONFINITE = 22
RIPPLE_MESSAGES = {
    VALVE_UNREACHABLE: "the valve cannot reach the asked pressure: the line's own mean "
    "pressure losses downstream of the sensor exceed it (lower the pressure, or move the "
    "sensor downstream)",
    LINE_NONFINITE: "the ripple solve produced non-finite harmonics",
}


class RippleResult(eqx.Module):
    """A ripple point (SI, gauge; complex amplitudes per harmonic of the tooth-passing
    frequency, order k = 1..K).

    Attributes:
        frequency: f_k = k z n / 60 (Hz), (K,).
        pressure: at the sensor (Pa), (K,); ``port_pressure`` at the delivery port.
        flow: the delivered flow ripple at the port (m^3/s), (K,).
        norton_pressure: the sensor ripple from Q_s and Z_s alone (no cross-harmonic terms).
        transfer: the pump's harmonic transfer matrix in real form (2K, 2K), flow harmonics
            [Re Q; Im Q] per port-pressure harmonics [Re P; Im P]
            (:class:`.hydraulics.ripple.SourceCharacteristics`).
        source_flow, source_impedance: ISO 10767-1's Q_s (m^3/s) and Z_s (Pa s/m^3).
        line_impedance: the line's input impedance at the port (Pa s/m^3).
        anechoic, blocked: ISO 10767-1's anechoic and blocked pressure ripple (Pa).
        mean_pressure: at the sensor (Pa); ``port_mean_pressure`` at the port, where the pump
            was solved; ``mean_flow`` (m^3/s, at the line's density).
        valve_area: the valve's area (m^2), set or solved.
        pump: the coupled steady state (:class:`gpjax_pump.coupling.PumpResult`).
        result: 0, a code of the coupled solve, or one of :data:`RIPPLE_MESSAGES`.
    """

    frequency: Array
    pressure: Array
    port_pressure: Array
    flow: Array
    norton_pressure: Array
    transfer: Array
    source_flow: Array
    source_impedance: Array
    line_impedance: Array
    anechoic: Array
    blocked: Array
    mean_pressure: Array
    port_mean_pressure: Array
    mean_flow: Array
    valve_area: Array
    pump: cp.PumpResult
    stage_residual: Array
    result: Array

    @property
    def converged(self):
        return self.result == cp.CONVERGED


# Compiled once per pump structure and number of harmonics, whether called on its own or from
# an eager :func:`solve_ripple` (inside a traced caller it is inlined).
source_characteristics = eqx.filter_jit(hr.source_characteristics)


def line_fluid(oil, temperature, pressure) -> Fluid:
    """The oil's density, modulus and viscosity at the line's mean pressure (Pa gauge)."""
    o = oil.at(temperature)
    rho, k = o.density_and_bulk_modulus(pressure)
    return Fluid(rho, k, o.dynamic_viscosity(pressure))


def norton_ripple(source_flow, source_impedance, load_impedance):
    """P = Q_s Z_s Z_L / (Z_s + Z_L): the pressure a Norton source makes across a load."""
    return source_flow * source_impedance * load_impedance / (source_impedance + load_impedance)


def rms(p):
    """Overall RMS of harmonics given as complex amplitudes."""
    return jnp.sqrt(0.5 * jnp.sum(jnp.abs(p) ** 2, axis=-1))


def coupled_harmonics(transfer, z_line, q_s):
    """Port pressure harmonics P with P = Z_L Q, Q = Q_s + H P (real form of H)."""
    k = z_line.shape[0]
    zr, zi = jnp.real(z_line), jnp.imag(z_line)
    zmat = jnp.block([[jnp.diag(zr), -jnp.diag(zi)], [jnp.diag(zi), jnp.diag(zr)]])
    qv = jnp.concatenate([jnp.real(q_s), jnp.imag(q_s)])
    a = jnp.eye(2 * k) - zmat @ transfer
    pv = jnp.linalg.solve(a, zmat @ qv)
    return pv[:k] + 1j * pv[k:]


def _sensor(line: DeliveryLine, sensor: int, sensor_position):
    return float(line.sensors[sensor]) if sensor_position is None else float(sensor_position)


def port_operating_point(model, op: OperatingPoint, line: DeliveryLine, x: float):
    """The operating point at the pump's port: ``op`` with its delivery pressure moved from
    the sensor at ``x`` (m) to the port by the line's mean losses between them (or, for a
    valve of set area, from the valve's law).

    The losses depend on the flow the solve is to give, so they are taken at the theoretical
    flow: they are tenths of a bar, and the leakage's few percent move the mean at the sensor
    by about 0.01 bar (the mean there is reported as it comes out)."""
    fluid = line_fluid(model.hydraulics.oil, op.temperature, op.p_delivery)
    valve = line.valve
    q_guess = model.displacement * op.speed / (2.0 * np.pi)
    if _set_area(line):
        tail = le.valve_drop(valve.area, q_guess, valve.cq, fluid.density)
        p_port = line.tank_pressure + tail + le.mean_drop(line.elements, q_guess, fluid)
    else:
        p_port = op.p_delivery + le.mean_drop(le.upstream(line, x), q_guess, fluid)
    return OperatingPoint(op.speed, op.p_suction, p_port, op.temperature)


def check_reachable(model, op: OperatingPoint, line: DeliveryLine, x: float) -> None:
    """Raise :class:`~gpjax_pump.line.LineFileError` before any work where the valve cannot
    make the asked mean pressure at the sensor: the line's mean losses downstream of it, at
    the theoretical flow, reach the pressure over the tank's (or, for a valve of set area,
    the losses alone give more than asked, so no flow through the valve could make it)."""
    from .line.loader import LineFileError

    fluid = line_fluid(model.hydraulics.oil, op.temperature, op.p_delivery)
    q = model.displacement * op.speed / (2.0 * np.pi)
    down = float(le.mean_drop(le.downstream(line, x), q, fluid))
    head = float(op.p_delivery) - float(line.tank_pressure)
    if _set_area(line):
        return
    if down >= head:
        raise LineFileError(
            f"valve: cannot reach {float(op.p_delivery) / u.BAR:g} bar at the sensor at "
            f"{x * 1e3:g} mm: the line's mean losses after the sensor are "
            f"{down / u.BAR:.3g} bar at {q / u.LPM:.3g} L/min over a tank at "
            f"{float(line.tank_pressure) / u.BAR:g} bar",
            key="valve",
            value=float(op.p_delivery) / u.BAR,
            allowed=f"a delivery pressure above {(down + float(line.tank_pressure)) / u.BAR:.3g}"
            " bar, a sensor further downstream, or wider pipes after it",
            source=line.source or None,
        )


def _set_area(line: DeliveryLine) -> bool:
    a = line.valve.area
    return not isinstance(a, jax.core.Tracer) and float(a) > 0.0


def ripple_from_steady(
    model,
    op_port: OperatingPoint,
    res: cp.PumpResult,
    line: DeliveryLine,
    orders: int = 10,
    sensor: int = 0,
    sensor_position=None,
) -> RippleResult:
    """Steps 2-4 of the module notes from the coupled steady state ``res`` at ``op_port`` (the
    pump's port at the line's mean pressure; :func:`port_operating_point`).

    Called eagerly, its two compiled parts are the pump's source characteristics (compiled
    once per pump structure and number of harmonics, whatever the line) and the line's
    response (compiled once per line); traced, it is inlined."""
    x = _sensor(line, sensor, sensor_position)
    p_port = op_port.p_delivery
    hyd = hydraulics(model.pump, model.geometry, cp.micromotion(model.pump, res.eccentricity))
    fluid = line_fluid(model.hydraulics.oil, op_port.temperature, p_port)
    rho_s = hyd.oil.at(op_port.temperature).density(op_port.p_suction)
    q_mean = res.hydraulic.flow * rho_s / fluid.density
    src = source_characteristics(
        hyd, op_port, model.options, res.hydraulic.solution.p0, orders, fluid.density
    )
    omega = jnp.arange(1, orders + 1) * model.pump.gears.teeth * op_port.speed
    out = _line_response(line, x, omega, fluid, p_port, q_mean, src)
    code = res.result
    code = jnp.where((code == cp.CONVERGED) & (out["drop_v"] <= 0.0), VALVE_UNREACHABLE, code)
    code = jnp.where((code == cp.CONVERGED) & ~out["ok"], LINE_NONFINITE, code)
    return RippleResult(
        frequency=omega / (2.0 * np.pi),
        pressure=out["pressure"],
        port_pressure=out["port_pressure"],
        flow=out["flow"],
        norton_pressure=out["norton_pressure"],
        transfer=src.transfer,
        source_flow=src.source_flow,
        source_impedance=src.source_impedance,
        line_impedance=out["line_impedance"],
        anechoic=out["anechoic"],
        blocked=src.source_flow * src.source_impedance,
        mean_pressure=out["mean_pressure"],
        port_mean_pressure=p_port,
        mean_flow=q_mean,
        valve_area=out["valve_area"],
        pump=res,
        stage_residual=src.stage_residual,
        result=code.astype(jnp.int32),
    )


@eqx.filter_jit
def _line_response(line: DeliveryLine, x: float, omega, fluid, p_port, q_mean, src):
    """The line's mean pressures and valve, and the coupled harmonics at the port and the
    sensor at ``x`` (m), from the pump's source characteristics ``src``."""
    up_el, down_el = le.upstream(line, x), le.downstream(line, x)
    valve = line.valve
    p_sensor = p_port - le.mean_drop(up_el, q_mean, fluid)
    p_valve = p_port - le.mean_drop(line.elements, q_mean, fluid)
    drop_v = p_valve - line.tank_pressure
    area = valve.area if _set_area(line) else le.valve_area(drop_v, q_mean, valve.cq, fluid.density)
    r_valve = le.valve_resistance(jnp.maximum(drop_v, 1.0), q_mean)
    z_line = le.input_impedance(line.elements, omega, fluid, q_mean, r_valve)
    p_port_k = coupled_harmonics(src.transfer, z_line, src.source_flow)
    to_sensor = (
        le.end_vector(down_el, omega, fluid, q_mean, r_valve)[..., 0]
        / le.end_vector(line.elements, omega, fluid, q_mean, r_valve)[..., 0]
    )
    zs = src.source_impedance
    pipe = le.first_pipe(line)
    if pipe is None:
        anechoic = src.source_flow * zs
    else:
        anechoic = norton_ripple(src.source_flow, zs, le.characteristic(pipe, omega, fluid)[1])
    return {
        "pressure": p_port_k * to_sensor,
        "port_pressure": p_port_k,
        "flow": p_port_k / z_line,
        "norton_pressure": norton_ripple(src.source_flow, zs, z_line) * to_sensor,
        "line_impedance": z_line,
        "anechoic": anechoic,
        "mean_pressure": p_sensor,
        "valve_area": area,
        "drop_v": drop_v,
        "ok": jnp.all(jnp.isfinite(p_port_k)) & jnp.all(jnp.isfinite(zs)),
    }


def solve_ripple(
    model,
    op: OperatingPoint,
    line: DeliveryLine,
    orders: int = 10,
    sensor: int = 0,
    sensor_position=None,
    ecc0=None,
) -> RippleResult:
    """The pressure ripple of ``model``'s pump in ``line`` at ``op`` (one point; jit-able with
    ``line``, ``orders``, ``sensor`` and ``sensor_position`` fixed, e.g. closed over).

    ``op.p_delivery`` is the mean pressure asked at the sensor: ``line.sensors[sensor]``, or
    ``sensor_position`` (m from the port) where given. The steady state is
    :func:`gpjax_pump.solver.solve` at the port's operating point, so its compiled program is
    the one a plain point uses.
    """
    from .solver import solve

    x = _sensor(line, sensor, sensor_position)
    op_port = port_operating_point(model, op, line, x)
    res = solve(model, op_port, ecc0)
    return ripple_from_steady(model, op_port, res, line, orders, sensor, sensor_position)


def time_history(harmonics, teeth: int, speed, points_per_pitch: int = 64):
    """(shaft angle (rad), time (s), ripple net of its mean (Pa)) over one revolution from the
    complex harmonics of the tooth-passing frequency (an inverse Fourier series)."""
    harmonics = np.asarray(harmonics)
    n = teeth * points_per_pitch
    phi = 2.0 * np.pi * np.arange(n) / n
    k = np.arange(1, harmonics.shape[-1] + 1) * teeth
    p = np.real(np.exp(1j * np.outer(phi, k)) @ harmonics)
    return phi, phi / float(speed), p


def _polar(x, scale=1.0):
    x = complex(x)
    return abs(x) / scale, float(np.degrees(np.angle(x)))


def ripple_to_engineering(r: RippleResult, teeth: int, speed, line: DeliveryLine, sensor=0):
    """JSON-ready values of one (unbatched) :class:`RippleResult`, engineering units in the
    keys."""
    from .solver import RESULT_MESSAGES

    code = int(r.result)
    messages = {**RESULT_MESSAGES, **RIPPLE_MESSAGES}
    _, _, p = time_history(np.asarray(r.pressure), teeth, speed)

    def rows(x, scale, key):
        out = []
        for i, v in enumerate(np.asarray(x)):
            a, ph = _polar(v, scale)
            out.append({"order": i + 1, key: a, "phase_deg": ph})
        return out

    harmonics = [
        {"order": i + 1, "frequency_Hz": float(f), **dict(zip(("amplitude_bar", "phase_deg"),
                                                          _polar(v, u.BAR), strict=True))}
        for i, (f, v) in enumerate(zip(np.asarray(r.frequency), np.asarray(r.pressure),
                                       strict=True))
    ]  # fmt: skip
    return {
        "mean_pressure_bar": float(r.mean_pressure) / u.BAR,
        "port_mean_pressure_bar": float(r.port_mean_pressure) / u.BAR,
        "mean_flow_lpm": float(r.mean_flow) / u.LPM,
        "ripple_peak_to_peak_bar": float(np.max(p) - np.min(p)) / u.BAR,
        "ripple_rms_bar": float(rms(jnp.asarray(r.pressure))) / u.BAR,
        "valve_area_mm2": float(r.valve_area) / 1e-6,
        "sensor": line.sensor_names[sensor] if line.sensor_names else "",
        "harmonics": harmonics,
        "norton_harmonics": rows(r.norton_pressure, u.BAR, "amplitude_bar"),
        "source_flow_ripple": rows(r.source_flow, u.LPM, "amplitude_lpm"),
        "source_impedance": rows(r.source_impedance, 1.0, "magnitude_Pa_s_per_m3"),
        "line_impedance": rows(r.line_impedance, 1.0, "magnitude_Pa_s_per_m3"),
        "anechoic_ripple": rows(r.anechoic, u.BAR, "amplitude_bar"),
        "blocked_ripple": rows(r.blocked, u.BAR, "amplitude_bar"),
        "anechoic_ripple_rms_bar": float(rms(jnp.asarray(r.anechoic))) / u.BAR,
        "blocked_ripple_rms_bar": float(rms(jnp.asarray(r.blocked))) / u.BAR,
        "converged": code == cp.CONVERGED,
        "result": messages.get(code, f"result code {code}"),
    }


class MeasuredHarmonics(eqx.Module):
    """Harmonics of a measured pressure history (SI, complex amplitudes, phases referred to
    the record's first sample): ``tooth`` at the tooth-passing orders k z (k = 1..K),
    ``shaft`` at the shaft orders 1..z - 1 between them (the coupling and manufacturing
    errors, which the model has none of), the ``revolutions`` analysed and the record's
    ``mean`` (Pa)."""

    tooth: Array
    shaft: Array
    revolutions: int = eqx.field(static=True)
    mean: Array


def measured_harmonics(time, pressure, speed, teeth: int, orders: int = 10) -> MeasuredHarmonics:
    """The tooth-passing and shaft-order harmonics of a regularly sampled record (s, Pa) at
    shaft speed ``speed`` (rad/s), from the FFT over the largest whole number of revolutions
    it holds (so that every order falls on a bin, without leakage between them), the record
    resampled linearly onto an integer number of samples per revolution.

    Raises ValueError where the record is shorter than one revolution or too coarse for the
    ``orders`` asked (fewer than 2 samples per period of the highest)."""
    t = np.asarray(time, dtype=float)
    p = np.asarray(pressure, dtype=float)
    period = 2.0 * np.pi / float(speed)
    revs = int(np.floor((t[-1] - t[0]) / period * (1.0 + 1e-9)))
    if revs < 1:
        raise ValueError(
            f"the record spans {(t[-1] - t[0]) / period:.3g} revolutions; allowed: at least one"
        )
    dt = float(np.median(np.diff(t)))
    per_rev = int(np.floor(period / dt))
    if per_rev < 2 * orders * teeth + 1:
        raise ValueError(
            f"{per_rev} samples a revolution resolve no more than order "
            f"{(per_rev - 1) // (2 * teeth)} of the tooth-passing frequency; asked {orders}"
        )
    n = revs * per_rev
    grid = t[0] + np.arange(n) * (revs * period / n)
    x = np.interp(grid, t, p)
    spec = np.fft.rfft(x) * 2.0 / n
    tooth = spec[revs * teeth * np.arange(1, orders + 1)]
    shaft = spec[revs * np.arange(1, teeth)]
    return MeasuredHarmonics(jnp.asarray(tooth), jnp.asarray(shaft), revs, jnp.asarray(x.mean()))
