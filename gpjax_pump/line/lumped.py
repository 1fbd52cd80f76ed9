"""A brute time-domain reference for the ripple solve: the pump's chamber equations and a finely
lumped line, integrated together from rest with a general-purpose stiff integrator (diffrax).

The line is cut into nodes and branches. Every pipe of length L becomes N segments (a node
every L / N; each node carries the compliance A dx / K of its half-segments, each segment
the inertance rho dx / A and Poiseuille's resistance 8 pi mu dx / A^2); a lumped volume adds its
compliance V / K to the node where it sits; an orifice is a branch with the turbulent orifice
law between the nodes either side; the valve discharges the last node to the tank by the same
law. The pump's delivery port discharges into the first node, with the external delivery
pressure of the chamber equations set to that node's pressure. Nothing is linearised, and no
transmission-line matrix appears: the reference shares with :func:`gpjax_pump.ripple.solve_ripple`
only the chamber equations and the oil's mean properties in the line. Only ``"steady"`` pipe
friction has a lumped form; the comparison uses lines of such pipes.

It is slow (seconds to minutes a revolution), and lives here for the tests, the benchmark and
``experiments/ripple_time_domain.py``.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..hydraulics import steady as st
from ..hydraulics.model import Hydraulics, OperatingPoint
from .elements import DeliveryLine, Fluid, Orifice, Pipe, Volume, positions


@dataclasses.dataclass(frozen=True)
class Ladder:
    """The lumped line: node compliances (m^3/Pa), node positions (m), pipe segments (from,
    to, inertance, resistance), orifice branches (from, to, area, cq), the valve (area, cq)."""

    compliance: np.ndarray
    position: np.ndarray
    seg_from: np.ndarray
    seg_to: np.ndarray
    inertance: np.ndarray
    resistance: np.ndarray
    ori_from: np.ndarray
    ori_to: np.ndarray
    ori_area: np.ndarray
    ori_cq: np.ndarray
    valve_area: float
    valve_cq: float
    tank: float


def ladder(line: DeliveryLine, fluid: Fluid, valve_area: float, dx: float) -> Ladder:
    """Lump ``line`` with segments no longer than ``dx`` (m)."""
    k = float(fluid.bulk_modulus)
    rho, mu = float(fluid.density), float(fluid.viscosity)
    comp, pos = [0.0], [0.0]
    sf, stt, ind, res = [], [], [], []
    of, ot, oa, oc = [], [], [], []
    node = 0
    for e, (a, _) in zip(line.elements, positions(line), strict=True):
        if isinstance(e, Pipe):
            if e.friction != "steady":
                raise ValueError(f"the lumped line has steady friction only, not {e.friction!r}")
            n = max(1, int(np.ceil(float(e.length) / dx)))
            h = float(e.length) / n
            area = np.pi * float(e.diameter) ** 2 / 4.0
            kk = float(e.bulk_modulus) if float(e.bulk_modulus) > 0 else k
            for i in range(n):
                comp[node] += area * h / (2.0 * kk)
                comp.append(area * h / (2.0 * kk))
                pos.append(a + (i + 1) * h)
                sf.append(node)
                stt.append(node + 1)
                ind.append(rho * h / area)
                res.append(8.0 * np.pi * mu * h / area**2)
                node += 1
        elif isinstance(e, Volume):
            comp[node] += float(e.volume) / k
        elif isinstance(e, Orifice):
            comp.append(0.0)
            pos.append(a)
            of.append(node)
            ot.append(node + 1)
            oa.append(float(e.area))
            oc.append(float(e.cq))
            node += 1
    comp = np.asarray(comp)
    if np.any(comp <= 0.0):
        raise ValueError("every node of the lumped line needs a compliance (a pipe or volume)")
    return Ladder(
        comp,
        np.asarray(pos),
        np.asarray(sf, int),
        np.asarray(stt, int),
        np.asarray(ind),
        np.asarray(res),
        np.asarray(of, int),
        np.asarray(ot, int),
        np.asarray(oa),
        np.asarray(oc),
        float(valve_area),
        float(line.valve.cq),
        float(line.tank_pressure),
    )


def _orifice(dp, area, cq, rho):
    # A laminar core over 1 Pa keeps the law smooth through zero (it never gets there).
    return cq * area * dp * jnp.sqrt(2.0 / rho) / jnp.power(dp * dp + 1.0, 0.25)


def integrate(
    hyd: Hydraulics,
    op: OperatingPoint,
    p0,
    lad: Ladder,
    fluid: Fluid,
    mean_flow: float,
    revolutions: float,
    samples_per_rev: int = 768,
    rtol: float = 1e-7,
):
    """Integrate the pump (from its orbit ``p0`` at constant pressure, Pa) and the lumped line
    (from its mean state at ``mean_flow``) over ``revolutions``; returns (t (s), node
    pressures (Pa) over the last two revolutions at ``samples_per_rev`` uniform times each,
    (2 samples, nodes), diffrax's result and its step count)."""
    import diffrax

    z = hyd.teeth
    n = 2 * z + 2
    w = hyd.oil.vapour_floor
    rho = float(fluid.density)
    nn = lad.compliance.shape[0]
    ns = lad.inertance.shape[0]
    omega = float(op.speed)

    # Mean state: the valve passes the mean flow, the drops add up toward the port.
    p_mean = np.zeros(nn)
    p_mean[-1] = lad.tank + 0.5 * rho * (mean_flow / (lad.valve_cq * lad.valve_area)) ** 2
    seg_of = {int(b): i for i, b in enumerate(lad.seg_to)}
    ori_of = {int(b): i for i, b in enumerate(lad.ori_to)}
    for j in range(nn - 1, 0, -1):
        if j in seg_of:
            p_mean[j - 1] = p_mean[j] + lad.resistance[seg_of[j]] * mean_flow
        else:
            i = ori_of[j]
            p_mean[j - 1] = (
                p_mean[j] + 0.5 * rho * (mean_flow / (lad.ori_cq[i] * lad.ori_area[i])) ** 2
            )
    comp = jnp.asarray(lad.compliance)

    def rhs(t, y, _):
        s, pb, ql = y[:n], y[n : n + nn], y[n + nn :]
        p_line = pb * u.BAR
        q = ql * u.LPM
        phi = omega * t
        opt = OperatingPoint(op.speed, op.p_suction, p_line[0], op.temperature)
        nd = hyd.node(phi)
        ds = omega * st.log_rhs(hyd, opt)(nd, s)
        p = st.from_log(st.clip_state(s, opt), w)
        q_pump = -hyd.flows(phi, p, opt)["delivery_port"][0] / rho
        net = jnp.zeros(nn).at[0].add(q_pump)
        net = net.at[lad.seg_from].add(-q).at[lad.seg_to].add(q)
        if lad.ori_area.size:
            dp_o = p_line[lad.ori_from] - p_line[lad.ori_to]
            qo = _orifice(dp_o, jnp.asarray(lad.ori_area), jnp.asarray(lad.ori_cq), rho)
            net = net.at[lad.ori_from].add(-qo).at[lad.ori_to].add(qo)
        qv = _orifice(p_line[-1] - lad.tank, lad.valve_area, lad.valve_cq, rho)
        net = net.at[-1].add(-qv)
        dp = net / comp / u.BAR
        dq = (p_line[lad.seg_from] - p_line[lad.seg_to] - jnp.asarray(lad.resistance) * q) / (
            jnp.asarray(lad.inertance)
        )
        return jnp.concatenate([ds, dp, dq / u.LPM])

    y0 = jnp.concatenate(
        [
            st.to_log(jnp.asarray(p0), w),
            jnp.asarray(p_mean) / u.BAR,
            jnp.full(ns, mean_flow / u.LPM),
        ]
    )
    period = 2.0 * np.pi / omega
    t1 = revolutions * period
    ts = t1 - 2.0 * period + period * np.arange(2 * samples_per_rev) / samples_per_rev
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(rhs),
        diffrax.Kvaerno5(),
        0.0,
        t1,
        period / 20000.0,
        y0,
        saveat=diffrax.SaveAt(ts=jnp.asarray(ts)),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol),
        max_steps=2_000_000,
        throw=False,
    )
    return ts, sol.ys[:, n : n + nn] * u.BAR, sol.result, sol.stats["num_steps"]


def harmonics(p, teeth: int, orders: int):
    """Complex amplitudes of the tooth-passing harmonics of one revolution's uniform samples
    (..., samples along axis 0): X(t) = Re sum_k X_k exp(i k z omega t) + shaft orders."""
    n = p.shape[0]
    spec = np.fft.rfft(np.asarray(p), axis=0) * 2.0 / n
    return spec[np.arange(1, orders + 1) * teeth]
