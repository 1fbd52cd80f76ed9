"""The pump as a source of flow ripple: its ISO 10767-1 characteristics from the chamber model.

The delivery pressure the chambers see through the port orifice is the model's boundary. For a
ripple of a few bar on a mean of tens to hundreds, the pump's response to the pressure ripple P
at its port is linear about the periodic orbit at the mean pressure: the delivered flow is

    Q(phi) = Q_s(phi) + (H P)(phi),

Q_s the flow into a constant pressure (the orbit's own delivered flow: the Norton source flow
ripple of ISO 10767-1) and H the orbit's linearised response to a boundary perturbation. The
chamber equations change with the angle, so H couples the harmonics of the tooth-passing
frequency (a harmonic transfer matrix); its diagonal is the source admittance, -1 / Z_s.

How H is found. A boundary ripple P(phi) = Re sum_k P_k exp(i k z phi) repeats every pitch, so
the linearised response is pitch-periodic up to the chamber shift S, like the orbit itself.
Oscillators that generate each harmonic are appended to the state (:func:`forced_system`) and
one pitch of the augmented system is integrated with the steady solver's Radau method, grid
and step control (:mod:`.integrate`), with its monodromy and its monodromy at every sample:
M = [[M_ss, M_sc], [0, R]]. The periodic response to the oscillators' start (Re P_k, Im P_k)
is ds0 = (S - M_ss)^-1 M_sc (as the steady solver's Newton step solves (S - M) ds = R), and
the samples' monodromies carry it over the pitch. The flow out of the port then follows from
the pump's mass balance (:func:`source_characteristics`). The tests check H against finite
differences of two forced periodic solves (:func:`forced_orbit`), nonlinear and independent of
the monodromies.

Harmonics are those of the tooth-passing frequency: order k is k z n / 60 Hz (thesis Eq. 216);
a complex amplitude X_k means X(t) = Re(X_k exp(i k z omega t)).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import integrate as ig
from . import steady as st
from .model import Hydraulics, OperatingPoint

Array = jax.Array


def _with_delivery(op: OperatingPoint, p) -> OperatingPoint:
    return OperatingPoint(op.speed, op.p_suction, p, op.temperature)


def forced_system(hyd: Hydraulics, op: OperatingPoint, orders: int):
    """(make_node, f, jac) of the chamber equations in the solvers' log state, augmented by
    ``orders`` oscillators (u_k, v_k) (Pa), u_k' = -k z v_k, v_k' = k z u_k: the delivery
    boundary is p_D + sum_k u_k, so (u_k, v_k) = (Re P_k, Im P_k) at phi = 0 drives
    Re(P_k exp(i k z phi)).

    Oscillators rather than constant coefficients of cos and sin: the step derivatives hold
    the Jacobian at each step's start, and with constant coefficients the forcing's columns
    would hold its phase there too, delaying it by half a step (10 degrees at the tenth
    order); an oscillator's columns are constant and exact."""
    z = hyd.teeth
    n = 2 * z + 2
    rate = np.arange(1, orders + 1) * float(z)
    omega = np.zeros((2 * orders, 2 * orders))
    idx = np.arange(orders)
    omega[idx, orders + idx] = -rate
    omega[orders + idx, idx] = rate
    omega = jnp.asarray(omega)

    def split(y):
        s, c = y[:n], y[n:]
        return s, c, _with_delivery(op, op.p_delivery + jnp.sum(c[:orders]))

    def f(nd, y):
        s, c, opf = split(y)
        return jnp.concatenate([st.log_rhs(hyd, opf)(nd, s), omega @ c])

    def jac(nd, y):
        s, c, opf = split(y)
        fs, js = st.log_jacobian(hyd, opf)(nd, s)

        def boundary(p):
            return st.log_rhs(hyd, _with_delivery(op, p))(nd, s)

        _, d = jax.jvp(boundary, (opf.p_delivery,), (jnp.ones_like(opf.p_delivery),))
        m = c.shape[0]
        drive = jnp.concatenate([jnp.ones(orders), jnp.zeros(orders)])
        top = jnp.concatenate([js, d[:, None] * drive[None, :]], axis=1)
        bottom = jnp.concatenate([jnp.zeros((m, n)), omega], axis=1)
        return jnp.concatenate([fs, omega @ c]), jnp.concatenate([top, bottom], axis=0)

    return hyd.node, f, jac


def forced_pitch(
    hyd: Hydraulics,
    op: OperatingPoint,
    opts: st.SolverOptions,
    s0,
    coeffs,
    sensitivity: bool,
):
    """One pitch of the augmented system from (s0, coeffs): (y_end, monodromy, stage residual,
    samples) as :func:`.integrate.integrate` returns them (with the samples' monodromies
    where ``sensitivity``)."""
    orders = coeffs.shape[0] // 2
    make_node, f, jac = forced_system(hyd, op, orders)
    alpha = 2.0 * np.pi / hyd.teeth
    method = ig.method(opts.stages)
    nodes = ig.step_nodes(make_node, 0.0, alpha, opts.steps, method)
    return ig.integrate(
        f,
        nodes,
        jnp.concatenate([s0, coeffs]),
        alpha,
        opts.steps,
        opts.stage_newton,
        sensitivity,
        True,
        make_node=make_node,
        tol=opts.stage_tol,
        sample_monodromy=sensitivity,
        extra=opts.stage_extra,
        method=method,
        jac=jac,
    )


def sample_angles(opts: st.SolverOptions, teeth: int) -> np.ndarray:
    """phi_k = (k + 1) alpha / steps: where the pitch's samples are."""
    return (2.0 * np.pi / teeth) * (np.arange(opts.steps) + 1.0) / opts.steps


def port_flow(hyd: Hydraulics, op: OperatingPoint, phi, p, p_port, density):
    """Volume flow (m^3/s) out of the delivery port into the line at ``p_port`` (Pa), for the
    volumes' gauge pressures ``p`` (Pa), at the line's ``density``."""
    m = hyd.flows(phi, p, _with_delivery(op, p_port))["delivery_port"][0]
    return -m / density


def spectrum(x, phi, teeth: int, orders: int):
    """Complex amplitudes X_k of the pitch-periodic samples ``x`` (..., steps) taken at the
    uniform angles ``phi``: X(phi) = Re sum_k X_k exp(i k z phi)."""
    k = np.arange(1, orders + 1) * teeth
    e = np.exp(-1j * np.outer(phi, k))  # (steps, orders)
    return 2.0 * jnp.tensordot(x, jnp.asarray(e), axes=([-1], [0])) / phi.shape[0]


class SourceCharacteristics(eqx.Module):
    """The pump at its port, linearised about the orbit at the mean delivery pressure (SI).

    Attributes:
        source_flow: Norton source flow ripple Q_s,k (m^3/s, complex), (orders,).
        transfer: the harmonic transfer matrix in real form, (2 orders, 2 orders): the flow
            harmonics [Re Q_k; Im Q_k] per unit port-pressure harmonics [Re P_k; Im P_k].
        source_impedance: Z_s,k = -1 / (the direct part of ``transfer`` at order k) (Pa s/m^3).
        flow_samples: the delivered flow into the constant pressure over the pitch (m^3/s).
        phi: the samples' angles (rad).
        stage_residual: the augmented pitch's largest stage residual.
    """

    source_flow: Array
    transfer: Array
    source_impedance: Array
    flow_samples: Array
    phi: Array
    stage_residual: Array


def source_characteristics(
    hyd: Hydraulics,
    op: OperatingPoint,
    opts: st.SolverOptions,
    p0,
    orders: int,
    density,
) -> SourceCharacteristics:
    """Q_s, H and Z_s of the pump at ``op`` from its orbit ``p0`` (gauge Pa at phi = 0)."""
    z = hyd.teeth
    n = 2 * z + 2
    m = 2 * orders
    w = hyd.oil.vapour_floor
    s0 = st.to_log(p0, w)
    y_end, big_m, sres, (ys, ms) = forced_pitch(hyd, op, opts, s0, jnp.zeros(m), True)
    S = jnp.asarray(st.shift_matrix(z))
    ds0 = jnp.linalg.solve(S - big_m[:n, :n], big_m[:n, n:])  # (n, m)
    dy0 = jnp.concatenate([ds0, jnp.eye(m)], axis=0)  # (n + m, m)
    phi = sample_angles(opts, z)
    s_k = ys[:, :n]
    ds_k = jnp.einsum("kij,jc->kic", ms[:, :n, :], dy0)  # (steps, n, m)
    fluid = hyd.oil.at(op.temperature)

    def one(ph, s, ds):
        p, dp_ds = jax.jvp(lambda x: st.from_log(x, w), (s,), (jnp.ones_like(s),))
        dp = dp_ds[:, None] * ds  # (n, m)
        rho, k = fluid.density_and_bulk_modulus(p)
        stored = (rho / k * hyd.node(ph).volume) @ dp  # d(sum rho V) per coefficient

        def suction_in(pp):
            return hyd.flows(ph, pp, op)["suction_port"][0]

        dm_s = jax.grad(suction_in)(p) @ dp
        return port_flow(hyd, op, ph, p, op.p_delivery, density), stored, dm_s

    q, stored, dm_s = jax.vmap(one)(jnp.asarray(phi), s_k, ds_k)  # (steps,), (steps, m) x2
    qs = spectrum(q, phi, z, orders)
    # The flow out of the port is the mass the pump takes in at suction less what it stores:
    # m_D = m_S - d/dt sum(rho V). Linearised from that balance, rather than from the port
    # orifice's law, the response does not hinge on the tiny lag of the delivery volume
    # behind the boundary (a few 1e-4 of the forcing through a short port orifice), which
    # the integrator's step derivatives resolve only to about a percent.
    omega_k = np.arange(1, orders + 1) * z * op.speed
    resp = (spectrum(dm_s.T, phi, z, orders)
            - 1j * omega_k * spectrum(stored.T, phi, z, orders)) / density  # fmt: skip
    # Columns: the oscillators' starts, [Re P; Im P].
    real = jnp.concatenate([jnp.real(resp).T, jnp.imag(resp).T], axis=0)
    k = np.arange(orders)
    # Direct part of the map P_k -> Q_k: Y = (Q(P = 1) - i Q(P = i)) / 2.
    y_dir = 0.5 * ((real[k, k] + real[orders + k, orders + k])
                   + 1j * (real[orders + k, k] - real[k, orders + k]))  # fmt: skip
    return SourceCharacteristics(
        source_flow=qs,
        transfer=real,
        source_impedance=-1.0 / y_dir,
        flow_samples=q,
        phi=jnp.asarray(phi),
        stage_residual=sres,
    )


def forced_orbit(hyd, op, opts, p0, coeffs, iterations: int = 4):
    """The periodic orbit with the boundary ripple ``coeffs`` (Pa) held fixed, by Newton
    from ``p0`` (Pa): (orbit at phi = 0 (Pa), the log states at the pitch's samples, residual
    (bar)). A second, nonlinear route to what :func:`source_characteristics` linearises (the
    tests' finite differences)."""
    z = hyd.teeth
    n = 2 * z + 2
    w = hyd.oil.vapour_floor
    S = jnp.asarray(st.shift_matrix(z))
    s = st.to_log(p0, w)

    def newton(_, s):
        y_end, big_m, _, _ = forced_pitch(hyd, op, opts, s, coeffs, True)
        return s + jnp.linalg.solve(S - big_m[:n, :n], y_end[:n] - S @ s)

    s = jax.lax.fori_loop(0, iterations, newton, s)
    y_end, _, _, ys = forced_pitch(hyd, op, opts, s, coeffs, False)
    res = st.residual_bar(s, y_end[:n] - S @ s)
    return st.from_log(s, w), ys, res


def forced_flow(hyd, op, opts, samples, density):
    """The port flow (m^3/s) at the samples (augmented log states) of a forced orbit."""
    z = hyd.teeth
    n = 2 * z + 2
    w = hyd.oil.vapour_floor
    orders = (samples.shape[1] - n) // 2
    phi = sample_angles(opts, z)

    def one(ph, y):
        pe = op.p_delivery + jnp.sum(y[n : n + orders])
        return port_flow(hyd, op, ph, st.from_log(y[:n], w), pe, density)

    return jax.vmap(one)(jnp.asarray(phi), samples)
